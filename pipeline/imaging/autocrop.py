"""Autocrop a microscope picture to the organism (thesis S9.1).

The published procedure: grayscale, threshold at 10/255, find contours, take
the bounding box of the largest contour by area, crop, resize to 50x50.

This version keeps those steps and defaults, and adds what real pictures
need so the crop does not depend on one camera or one renderer:

* grayscale is the largest per-channel difference from the background
  colour (``gray="contrast"``, background = median of the picture's
  border); on the dark background of a fluorescence picture this is the
  brightest channel, so a dim red (TRITC) region is not lost as it is with
  the luma weighting (0.299 R), and a picture on a light background still
  works; ``"max"`` is the brightest channel, ``"luma"`` the published
  grayscale;
* light Gaussian smoothing before the threshold, so pixel noise cannot make
  thousands of one-pixel "contours";
* the threshold is at least 10/255 of full scale but rises above the
  background when the background itself is brighter (noise floor
  estimated from the picture's border: median + 6 x robust sigma); if even
  that marks most of the frame as foreground, Otsu's threshold is used;
* the crop keeps only pixels inside the largest contour (debris inside the
  bounding box is blanked), and reports the contour's largest (Feret)
  diameter for the error-as-fraction-of-diameter of S9.1.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from pipeline.errors import InputError

DEFAULT_SIZE = 50          # S9.1: "resized (downsampled) to a constant resolution (50x50)"
DEFAULT_THRESHOLD = 10.0   # S9.1: "thresholding at 10/255"


class AutocropError(InputError):
    """No organism could be found in a picture."""


@dataclass(frozen=True)
class Crop:
    """An organism cut out of a picture.

    rgb : (size, size, 3) float32 in [0, 1], pixels outside the organism 0
    mask : (size, size) bool, the organism (filled largest contour)
    bbox : (x, y, w, h) of the crop in the original picture (pixels)
    feret_px : largest diameter of the organism's outline (original pixels)
    threshold : the threshold used, on the 0..255 scale
    """

    rgb: np.ndarray
    mask: np.ndarray
    bbox: tuple[int, int, int, int]
    feret_px: float
    threshold: float


def to_float_rgb(image: np.ndarray) -> np.ndarray:
    """(H, W, 3) float32 in [0, 1] from uint8/uint16/float pictures; a
    2-D picture becomes three equal channels."""
    img = np.asarray(image)
    if img.ndim == 2:
        img = np.repeat(img[..., None], 3, axis=2)
    if img.ndim != 3 or img.shape[2] < 3:
        raise AutocropError(problem=f"expected an (H, W, 3) picture, got shape {img.shape}")
    img = img[..., :3]
    if img.dtype == np.uint8:
        return img.astype(np.float32) / 255.0
    if img.dtype == np.uint16:
        return img.astype(np.float32) / 65535.0
    img = img.astype(np.float32)
    m = float(np.nanmax(img)) if img.size else 0.0
    return img / m if m > 1.0 else img


def border_colour(rgb: np.ndarray) -> np.ndarray:
    """Median colour of a 4 % wide frame around the picture."""
    h, w = rgb.shape[:2]
    b = max(1, int(round(0.04 * min(h, w))))
    ring = np.concatenate([rgb[:b].reshape(-1, 3), rgb[-b:].reshape(-1, 3),
                           rgb[:, :b].reshape(-1, 3), rgb[:, -b:].reshape(-1, 3)])
    return np.median(ring, axis=0)


def grayscale(rgb: np.ndarray, mode: str = "contrast") -> np.ndarray:
    if mode == "contrast":
        bg = border_colour(rgb)
        if float(bg.max()) < 0.25:    # dark background: plain brightest channel (bg is noise)
            return rgb.max(axis=2)
        return np.abs(rgb - bg[None, None, :]).max(axis=2)
    if mode == "max":
        return rgb.max(axis=2)
    if mode == "luma":  # cv2.COLOR_RGB2GRAY weights
        return rgb[..., 0] * 0.299 + rgb[..., 1] * 0.587 + rgb[..., 2] * 0.114
    raise ValueError(f"autocrop: gray must be 'contrast', 'max' or 'luma', not {mode!r}")


def _threshold(gray: np.ndarray, floor: float) -> float:
    """Threshold in [0, 1]: >= floor, above the border's noise floor."""
    h, w = gray.shape
    b = max(1, int(round(0.04 * min(h, w))))
    border = np.concatenate([gray[:b].ravel(), gray[-b:].ravel(), gray[:, :b].ravel(), gray[:, -b:].ravel()])
    med = float(np.median(border))
    sigma = 1.4826 * float(np.median(np.abs(border - med)))
    t = max(floor, med + 6.0 * sigma + 1e-6)
    if np.mean(gray > t) > 0.9:
        t8, _ = cv2.threshold(np.clip(gray * 255, 0, 255).astype(np.uint8), 0, 255,
                              cv2.THRESH_BINARY + cv2.THRESH_OTSU)
        t = max(floor, float(t8) / 255.0)
    return t


def feret_diameter(points: np.ndarray) -> float:
    """Largest distance between two points of an outline (via its hull)."""
    pts = np.asarray(points, float).reshape(-1, 2)
    if len(pts) < 2:
        return 0.0
    hull = cv2.convexHull(pts.astype(np.float32)).reshape(-1, 2)
    d = hull[:, None, :] - hull[None, :, :]
    return float(np.sqrt((d ** 2).sum(-1)).max())


def autocrop(image: np.ndarray, *, threshold: float = DEFAULT_THRESHOLD, size: int = DEFAULT_SIZE,
             gray: str = "contrast", smooth: bool = True) -> Crop:
    """Find the organism and crop it to a ``size`` x ``size`` frame (S9.1).

    ``threshold`` is on the 0..255 scale (10 in the paper). Raises
    :class:`AutocropError` when nothing lies above the threshold.
    """
    rgb = to_float_rgb(image)
    g = grayscale(rgb, gray)
    h, w = g.shape
    if smooth:
        s = max(0.8, 0.004 * min(h, w))
        g = cv2.GaussianBlur(g, (0, 0), s)
    t = _threshold(g, threshold / 255.0)
    binary = (g > t).astype(np.uint8)
    k = max(1, int(round(0.006 * min(h, w))))
    if k > 1:  # open away isolated specks a few pixels wide
        binary = cv2.morphologyEx(binary, cv2.MORPH_OPEN, np.ones((k, k), np.uint8))
    contours, _ = cv2.findContours(binary, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    if not contours:
        raise AutocropError(problem=f"no organism above the threshold ({t * 255:.1f}/255)")
    areas = [cv2.contourArea(c) for c in contours]
    c = contours[int(np.argmax(areas))]
    if max(areas) < 4:
        raise AutocropError(problem=f"largest bright region is only {max(areas):.0f} px")
    x, y, bw, bh = cv2.boundingRect(c)
    full = np.zeros((h, w), np.uint8)
    cv2.drawContours(full, [c], -1, 1, thickness=cv2.FILLED)
    # pixels outside the organism become black, so "none" is the darkest
    # cluster whatever the background was
    sub = rgb[y:y + bh, x:x + bw] * full[y:y + bh, x:x + bw, None]
    crop = cv2.resize(sub, (size, size), interpolation=cv2.INTER_AREA)
    m = cv2.resize(full[y:y + bh, x:x + bw].astype(np.float32), (size, size),
                   interpolation=cv2.INTER_AREA) > 0.5
    crop = crop * m[..., None]
    return Crop(rgb=crop.astype(np.float32), mask=m, bbox=(int(x), int(y), int(bw), int(bh)),
                feret_px=feret_diameter(c.reshape(-1, 2)), threshold=t * 255.0)
