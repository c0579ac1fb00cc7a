"""The viser web viewer for candidate designs (docs/architecture.md "Look and feel";
thesis Fig. 7.1-7.2: researchers choose what to build by looking).

:class:`ViewerApp` wires a :class:`~pipeline.viewer.catalog.Catalog` to a
``viser.ViserServer``: a filterable candidate list with the filters'
verdicts (S7.1, S7.2 / Fig. S4), the design as a coloured surface mesh
(passive cyan, contractile red), a replay of its simulated trajectories
(upright, inverted, the noisy transfer runs of S9.1) with the floor and the
centre-of-mass trace, a phase-offset colour map, build layers (S7.2 B1, S8),
side-by-side comparison, lab tracks and structural error (S9), and GLB/STL
export. All geometry comes from :mod:`pipeline.viewer.scene`.

Scene units are voxels (see scene module doc). The server binds 127.0.0.1
unless told otherwise.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from pipeline.design import CONTRACTILE, PASSIVE, Design
from pipeline.io import output_path
# in-vivo body length that puts lab tracks (um) into voxel units when the caller gives none
from pipeline.lattice import BODY_LENGTH_UM
from pipeline.viewer import scene as S
from pipeline.viewer.catalog import VERDICTS, Candidate, Catalog
from pipeline.angles import PHASE_NOISE_SIGMA

log = logging.getLogger("xenoloop.view")

SHOW_FILTERS = ["all", "selected", "passes B1-B3", "fails B1-B3", "unreadable", "has trajectory", "lab data"]
NO_TRAJ = "(at rest)"
COM_COLOUR = (30, 30, 30)
NOISY_COLOUR = (150, 150, 150)
OBJECT_COLOUR = (235, 200, 30)        # S10 objects, debris and pills: yellow, as in Figs. S10, S12, S13
OTHER_BODY_COLOUR = (120, 120, 220)   # other bodies of a collective scene
LAB_COLOUR = (255, 140, 0)
#: height of traces drawn on the floor (clear of the semi-transparent floor plane)
FLOOR_LINE_Z = 0.08
TRANSFER_COLOURS = {"upright": (130, 130, 130), "inverted": (150, 90, 200)}
COMPARE_GAP = 4.0
#: what the tissues are in the organism (thesis S8: Xenopus epidermis and
#: cardiac muscle progenitors)
TISSUE_NAMES = {PASSIVE: "passive tissue (epidermis)", CONTRACTILE: "contractile tissue (cardiac muscle)"}


@dataclass
class Slot:
    """What one of the two display slots (main, compare) currently shows."""

    name: str
    candidate: Candidate | None = None
    trajectories: dict[str, S.TrajectoryData] = field(default_factory=dict)
    traj_errors: dict[str, str] = field(default_factory=dict)
    traj_label: str = NO_TRAJ
    body: np.ndarray | None = None
    phase: np.ndarray | None = None
    parts: list[S.MeshPart] = field(default_factory=list)
    anim: S.Animation | None = None
    rest_offset: np.ndarray = field(default_factory=lambda: np.zeros(3))
    handles: list = field(default_factory=list)
    x_offset: float = 0.0
    note: str = ""
    layers_frame: object | None = None  # follows the centre of mass during replay
    drawn_points: list = field(default_factory=list)  # traces/tracks drawn (for the camera)


class ViewerApp:
    """A running viewer. ``start()`` returns the URL; ``stop()`` shuts it down.

    Parameters
    ----------
    catalog : the candidates to show
    host, port : where to bind (port 0 = any free port; viser moves to the
        next port when the one asked for is busy, so read :attr:`url`)
    export_dir : where the Export buttons write GLB/STL files
    env : environment for on-demand simulation (preset name or file)
    sim_seconds : evaluation time of on-demand simulation (None = preset's)
    record_hz : trajectory sample rate of on-demand simulation
    body_length_um : in-vivo body length that scales lab tracks to voxels
    fps : playback refresh rate (Hz)
    """

    def __init__(self, catalog: Catalog, host: str = "127.0.0.1", port: int = 8080,
                 export_dir: str | Path = "viewer_exports", env: str = "water",
                 sim_seconds: float | None = None, record_hz: float = 30.0,
                 body_length_um: float = BODY_LENGTH_UM, fps: float = 30.0):
        self.catalog = catalog
        self.host, self.port = host, port
        self.export_dir = Path(export_dir)
        self.env, self.sim_seconds, self.record_hz = env, sim_seconds, record_hz
        self.body_length_um = body_length_um
        self.fps = fps
        self.server = None
        self._lock = threading.RLock()
        self._stop = threading.Event()
        self._player: threading.Thread | None = None
        self._sim_cache: dict[str, dict[str, S.TrajectoryData]] = {}
        self.main = Slot("main")
        self.compare = Slot("compare")
        self._label_to_key: dict[str, str] = {}
        #: the colour legend drawn in the scene: (RGB or None for a text line, text)
        self.legend: list[tuple[tuple[int, int, int] | None, str]] = []
        self._legend_handles: list = []
        self._legend_points: np.ndarray | None = None
        self._play_t = 0.0
        self._updating_slider = False

    # ------------------------------------------------------------------ life
    @property
    def url(self) -> str:
        if self.server is None:
            raise RuntimeError("viewer not started")
        host = self.server.get_host()
        shown = "127.0.0.1" if host in ("0.0.0.0", "") else host
        return f"http://{shown}:{self.server.get_port()}/"

    def start(self) -> str:
        import viser

        self.server = viser.ViserServer(host=self.host, port=self.port, verbose=False)
        self.server.scene.set_up_direction("+z")
        self._build_gui()
        first = next((c for c in self.catalog.candidates if c.ok), None)
        if first is not None:
            self.show(first.key)
        self._player = threading.Thread(target=self._play_loop, name="xenoloop-view-player", daemon=True)
        self._player.start()
        return self.url

    def stop(self) -> None:
        self._stop.set()
        if self._player is not None:
            self._player.join(timeout=2)
        if self.server is not None:
            self.server.stop()

    def serve_forever(self, ready: Callable[[], None] | None = None) -> None:
        """Serve until Ctrl-C (SIGINT), SIGTERM or :meth:`stop`.

        In the main thread the signals only set the stop event (the previous
        handlers are restored afterwards), so a Ctrl-C that lands anywhere,
        even inside a viser or numpy call, ends the wait instead of raising
        there; shutdown then runs once, here. ``ready`` is called once the
        handlers are in place (the CLI prints the URL then, so a Ctrl-C sent
        as soon as the URL is seen is always handled)."""
        import signal

        previous: dict[int, object] = {}
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                previous[sig] = signal.signal(sig, lambda *_: self._stop.set())
        try:
            if ready is not None:
                ready()
            self._stop.wait()
        except KeyboardInterrupt:  # a handler we could not replace
            pass
        finally:
            for sig, handler in previous.items():
                signal.signal(sig, handler)
            self.stop()

    # ------------------------------------------------------------------- gui
    def _build_gui(self) -> None:
        gui = self.server.gui
        with gui.add_folder("Candidates"):
            self.g_filter = gui.add_text("Filter", "", hint="substring of id, run, cycle")
            self.g_show = gui.add_dropdown("Show", SHOW_FILTERS, initial_value="all")
            labels = self._candidate_options()
            self.g_cand = gui.add_dropdown("Candidate", labels or ["(none)"],
                                           initial_value=(labels or ["(none)"])[0])
            self.g_list = gui.add_markdown(self._list_markdown())
        with gui.add_folder("Design"):
            self.g_info = gui.add_markdown("")
        with gui.add_folder("Replay"):
            self.g_traj = gui.add_dropdown("Trajectory", [NO_TRAJ], initial_value=NO_TRAJ)
            self.g_play = gui.add_checkbox("Play", False)
            self.g_frame = gui.add_slider("Frame", min=0, max=1, step=1, initial_value=0)
            self.g_speed = gui.add_slider("Speed (x real time)", min=0.25, max=8.0, step=0.25, initial_value=1.0)
            self.g_time = gui.add_markdown("t = -")
            self.g_com = gui.add_checkbox("Centre-of-mass trace", True)
            self.g_noisy = gui.add_checkbox("All noisy runs' traces", True)
            self.g_sim = gui.add_button("Simulate upright + inverted",
                                        hint="runs pipeline.sim.simulate(record=30 Hz) for this design")
            self.g_sim_noisy = gui.add_button("Simulate 25 noisy runs (S9.1)",
                                              hint="phase noise N(0, (0.4 pi)^2) on contractile voxels")
            self.g_sim_status = gui.add_markdown("")
        with gui.add_folder("Show"):
            self.g_phase = gui.add_checkbox("Phase offsets (colour map)", False,
                                            hint="contractile voxels coloured by phase (cyclic hue); passive grey")
            self.g_layers = gui.add_checkbox("Build orientation + layers", False)
            self.g_floor = gui.add_checkbox("Floor", True)
            self.g_lab = gui.add_checkbox("Lab tracks", True)
            self.g_transfer = gui.add_checkbox("Transfer-check runs (S9.1)", True,
                                               hint="centre of mass of the noisy 60 s runs: upright grey, inverted violet")
            self.g_cmp_on = gui.add_checkbox("Side by side", False)
            self.g_cmp = gui.add_dropdown("Compare with", self._candidate_options() or ["(none)"])
            self.g_cmp_info = gui.add_markdown("")
        with gui.add_folder("Export"):
            self.g_glb = gui.add_button("Export GLB")
            self.g_stl = gui.add_button("Export STL")
            self.g_export = gui.add_markdown(f"writes to `{self.export_dir}` (1 unit = 1 voxel)")
        if self.catalog.problems:
            with gui.add_folder("Problems", expand_by_default=False):
                gui.add_markdown("\n".join(f"- {_md(p)}" for p in self.catalog.problems[:30]))

        self.g_filter.on_update(lambda _: self._refresh_list())
        self.g_show.on_update(lambda _: self._refresh_list())
        self.g_cand.on_update(lambda _: self._on_pick())
        self.g_traj.on_update(lambda _: self._on_traj())
        self.g_frame.on_update(lambda _: self._on_frame())
        for h in (self.g_phase, self.g_layers, self.g_floor, self.g_com, self.g_noisy, self.g_lab,
                  self.g_transfer):
            h.on_update(lambda _: self.redraw())
        self.g_cmp_on.on_update(lambda _: self._on_compare())
        self.g_cmp.on_update(lambda _: self._on_compare())
        self.g_play.on_update(lambda _: self._reset_clock())
        self.g_sim.on_click(lambda _: self._simulate_async())
        self.g_sim_noisy.on_click(lambda _: self._simulate_async(noisy=25))
        self.g_glb.on_click(lambda _: self._export("glb"))
        self.g_stl.on_click(lambda _: self._export("stl"))

    def _candidate_options(self, cands: list[Candidate] | None = None) -> list[str]:
        cands = self.catalog.candidates if cands is None else cands
        out = []
        for c in cands:
            lab = c.label()
            while lab in self._label_to_key and self._label_to_key[lab] != c.key:
                lab += " "
            self._label_to_key[lab] = c.key
            out.append(lab)
        return out

    def _list_markdown(self, cands: list[Candidate] | None = None) -> str:
        cands = self.catalog.candidates if cands is None else cands
        if not cands:
            return "*no candidate matches*"
        rows = ["| cycle | rank | id | run | B1 B2 B3 | to lab |", "|---|---|---|---|---|---|"]
        for c in cands[:60]:
            if c.error:
                rows.append(f"| {c.cycle if c.cycle is not None else ''} | | {_md(c.id)} | "
                            f"{c.run if c.run is not None else ''} | ⚠ unreadable | |")
                continue
            v = [{"pass": "✓", "fail": "✗"}.get(c.verdicts.get(b) or "", "–") for b in VERDICTS]
            sel = ("★ fallback" if c.fallback else "★ build") if c.selected else ""
            rows.append(f"| {c.cycle if c.cycle is not None else ''} | {c.rank if c.rank is not None else ''} | "
                        f"{_md(c.id)} | {c.run if c.run is not None else ''} | {' '.join(v)} | {sel} |")
        if len(cands) > 60:
            rows.append(f"\n… and {len(cands) - 60} more (narrow the filter)")
        rows.append("\nrank: robustness rank (S7.1); ✓ pass, ✗ fail (build filter S7.2); "
                    "★ build: selected for build; ★ fallback: sent to the lab although it fails B1-B3")
        errs = [c for c in cands if c.error]
        if errs:
            rows.append("")
            rows += [f"- ⚠ {_md(c.error)}" for c in errs[:10]]
        return "\n".join(rows)

    def _refresh_list(self) -> None:
        cands = self.catalog.filtered(self.g_filter.value, self.g_show.value)
        labels = self._candidate_options(cands)
        self.g_list.content = self._list_markdown(cands)
        if labels:
            current = self.g_cand.value
            self.g_cand.options = labels
            if current not in labels:
                self.g_cand.value = labels[0]
        else:
            self.g_cand.options = ["(none)"]

    # --------------------------------------------------------------- picking
    def _on_pick(self) -> None:
        key = self._label_to_key.get(self.g_cand.value)
        if key is not None:
            self.show(key)

    def show(self, key: str) -> None:
        """Show candidate ``key`` in the main slot (also used by tests)."""
        with self._lock:
            c = self.catalog.by_key(key)
            lab = next((l for l, k in self._label_to_key.items() if k == key and l in self.g_cand.options), None)
            if lab is not None and self.g_cand.value != lab:
                self.g_cand.value = lab  # keep the dropdown in step when shown from code
                if self.main.candidate is c:
                    return
            self._load_slot(self.main, c)
            self.g_info.content = self._info_markdown(c)
            labels = [NO_TRAJ] + list(self.main.trajectories)
            self.g_traj.options = labels
            first = next((l for l in labels if l.startswith("upright")), labels[1] if len(labels) > 1 else NO_TRAJ)
            self.main.traj_label = first
            self.g_traj.value = first
            self._bind_traj(self.main)
            self._reset_clock()
            self.redraw(frame_camera=True)

    def _load_slot(self, slot: Slot, c: Candidate) -> None:
        self._clear_slot(slot)
        slot.candidate = c
        slot.trajectories, slot.traj_errors = {}, {}
        for label, path in sorted(c.trajectories.items(), key=lambda kv: _traj_order(kv[0])):
            try:
                slot.trajectories[label] = S.load_trajectory(path, label)
            except ValueError as exc:
                slot.traj_errors[label] = str(exc)
        slot.trajectories.update(self._sim_cache.get(c.key, {}))

    def _bind_traj(self, slot: Slot) -> None:
        """Choose body/phase for the slot's current trajectory and animate."""
        c = slot.candidate
        slot.anim, slot.note = None, ""
        if c is None or c.design is None:
            slot.body = slot.phase = None
            return
        d = c.design
        slot.body, slot.phase = d.body, d.phase
        tr = slot.trajectories.get(slot.traj_label)
        if tr is not None:
            try:
                body, phase, how = S.body_for_trajectory(d, tr)
                slot.body, slot.phase = body, phase
                slot.note = how
            except ValueError as exc:
                slot.note = f"cannot replay: {exc}"
                tr = None
        slot.parts = S.design_parts(d, body=slot.body, phase=slot.phase, phase_map=self.g_phase.value)
        if tr is not None:
            slot.anim = S.make_animation(slot.parts, slot.body, tr)
            rest = np.argwhere(slot.body > 0).astype(float) + 0.5
            slot.rest_offset = slot.anim.centres[0].mean(axis=0) - rest.mean(axis=0)
        else:
            lo, _ = S.design_extent(slot.body)
            slot.rest_offset = np.array([-lo[0], -lo[1], -lo[2]])  # rest on the floor
        if slot is self.main:
            n = slot.anim.n_frames if slot.anim else 1
            self._updating_slider = True
            self.g_frame.max = max(n - 1, 1)
            self.g_frame.value = 0
            self._updating_slider = False

    def _on_traj(self) -> None:
        with self._lock:
            if self.g_traj.value == self.main.traj_label:
                return
            self.main.traj_label = self.g_traj.value
            self._bind_traj(self.main)
            self._sync_compare_traj()
            self._reset_clock()
            self.redraw()

    def _sync_compare_traj(self) -> None:
        if self.compare.candidate is None:
            return
        lab = self.main.traj_label
        if lab == NO_TRAJ or lab in self.compare.trajectories:
            self.compare.traj_label = lab
        else:  # same kind of run if it has one (upright / inverted), else its first
            kind = lab.split()[0]
            self.compare.traj_label = next((l for l in self.compare.trajectories if l.split()[0] == kind),
                                           next(iter(self.compare.trajectories), NO_TRAJ))
        self._bind_traj(self.compare)

    def _on_compare(self) -> None:
        with self._lock:
            self._clear_slot(self.compare)
            self.compare.candidate = None
            if self.g_cmp_on.value:
                key = self._label_to_key.get(self.g_cmp.value)
                if key is not None:
                    c = self.catalog.by_key(key)
                    self._load_slot(self.compare, c)
                    self._sync_compare_traj()
            c = self.compare.candidate
            self.g_cmp_info.content = "" if c is None else (
                f"right: **{_md(c.id)}** — {_md(c.error)}" if c.error else
                f"right: **{_md(c.id)}** — {c.design.n_voxels} voxels, "
                f"{100 * c.design.passive_fraction:.0f} % passive, {c.verdict_text()}"
                + (f", {c.selection_text()}" if c.selected else "") + f"; replay: {self.compare.traj_label}")
            self.redraw(frame_camera=True)

    # --------------------------------------------------------------- drawing
    def _clear_slot(self, slot: Slot) -> None:
        for h in reversed(slot.handles):  # children before their parent frame
            try:
                h.remove()
            except Exception:  # already gone on the client
                pass
        slot.handles = []

    def redraw(self, frame_camera: bool = False) -> None:
        """Rebuild the scene from the current state (toggles, slots)."""
        with self._lock:
            for slot in (self.main, self.compare):
                if slot.candidate is not None and slot.candidate.design is not None:
                    slot.parts = S.design_parts(slot.candidate.design, body=slot.body, phase=slot.phase,
                                                phase_map=self.g_phase.value)
                    if slot.anim is not None:
                        slot.anim = S.make_animation(slot.parts, slot.body,
                                                     slot.trajectories[slot.traj_label])
            # compare slot sits to the +x side of the main one
            main_hi = self._slot_extent(self.main)[1]
            cmp_lo = self._slot_extent(self.compare)[0]
            self.compare.x_offset = float(main_hi[0] - cmp_lo[0] + COMPARE_GAP) if self.compare.candidate else 0.0
            for slot in (self.main, self.compare):
                self._draw_slot(slot)
            self._draw_legend()
            self._draw_floor()
            self._apply_frame(int(self.g_frame.value))
            if frame_camera:
                self._frame_camera()

    def _slot_extent(self, slot: Slot) -> tuple[np.ndarray, np.ndarray]:
        if slot.body is None:
            return np.zeros(3), np.zeros(3)
        if slot.anim is not None:
            pts = [slot.anim.centres.reshape(-1, 3)]
            lo = np.min([p.min(axis=0) for p in pts], axis=0) - 0.5
            hi = np.max([p.max(axis=0) for p in pts], axis=0) + 0.5
            return lo, hi
        lo, hi = S.design_extent(slot.body)
        return lo + slot.rest_offset, hi + slot.rest_offset

    def _draw_slot(self, slot: Slot) -> None:
        sc = self.server.scene
        self._clear_slot(slot)
        slot.layers_frame = None
        slot.drawn_points = []
        c = slot.candidate
        if c is None or c.design is None:
            return
        root = f"/{slot.name}"
        frame = sc.add_frame(root, show_axes=False, position=(slot.x_offset, 0.0, 0.0))
        slot.handles.append(frame)
        for p in slot.parts:
            v = (p.vertices + slot.rest_offset).astype(np.float32)
            h = sc.add_mesh_simple(f"{root}/design/{p.name}", v, p.faces.astype(np.uint32),
                                   color=p.color, flat_shading=True, side="double")
            slot.handles.append(h)
        tr = slot.trajectories.get(slot.traj_label)
        if slot.anim is not None and tr is not None:      # a task scene's object(s), S10
            for oid, pts in tr.others.items():
                col = OBJECT_COLOUR if tr.other_kinds.get(oid) == "object" else OTHER_BODY_COLOUR
                slot.handles.append(sc.add_point_cloud(f"{root}/others/{oid}",
                                                       (pts[0] / slot.anim.voxel_size).astype(np.float32),
                                                       colors=col, point_size=0.9, point_shape="square"))
        lo, hi = self._slot_extent(slot)
        title = c.id + (f"  ★ {c.selection_text()}" if c.selected else "")
        slot.handles.append(sc.add_label(f"{root}/label", title, position=(lo[0], lo[1], hi[2] + 0.8)))
        tr = slot.trajectories.get(slot.traj_label)
        if slot.anim is not None and self.g_com.value:
            seg = S.com_segments(slot.anim.com)
            if len(seg):
                slot.handles.append(sc.add_line_segments(f"{root}/com", seg.astype(np.float32),
                                                         colors=COM_COLOUR, thickness=0.08))
                # its shadow on the floor, comparable with lab tracks and noisy runs
                slot.handles.append(sc.add_line_segments(f"{root}/com_floor", _on_floor(seg),
                                                         colors=COM_COLOUR, thickness=0.05))
        if self.g_noisy.value:
            for lab, other in slot.trajectories.items():
                if lab == slot.traj_label or not _is_noisy(lab) or other.n_frames < 2:
                    continue
                vs = slot.anim.voxel_size if slot.anim else S.infer_voxel_size_any(other.pos[0]) or 0.05
                seg = S.com_segments(other.com / vs)
                slot.handles.append(sc.add_line_segments(f"{root}/noisy/{lab}", _on_floor(seg),
                                                         colors=NOISY_COLOUR, thickness=0.06))
        if self.g_layers.value:
            self._draw_layers(slot, root)
        if self.g_lab.value and c.lab_tracks:
            self._draw_lab_tracks(slot, root, tr)
        if self.g_transfer.value and c.silico_runs:
            self._draw_transfer_runs(slot, root)

    def _draw_layers(self, slot: Slot, root: str) -> None:
        sc = self.server.scene
        c = slot.candidate
        R = S.parse_rotation(c.rotation) if c.rotation else None
        if R is None and c.design is not None:
            R = S.parse_rotation(c.design.extra.get("build"))
        # the shown body may be a rotated copy (inverted replay): x_shown = Q x,
        # so the build rotation in the shown frame is R Q^T
        Q = S.find_rotation(c.design.body, slot.body)
        if Q is None:
            return
        R_shown = (np.eye(3, dtype=int) if R is None else R) @ Q.T
        # bands are drawn on the body at rest (frame 0 placement) under a
        # frame that follows the centre of mass during replay
        slot.layers_frame = sc.add_frame(f"{root}/layers", show_axes=False)
        slot.handles.append(slot.layers_frame)
        bands = S.layer_bands(slot.body, R_shown)
        for b in bands:
            v, f = S.band_box_mesh(b)
            col = S.BAND_COLOURS[b.index % 2]
            slot.handles.append(sc.add_mesh_simple(f"{root}/layers/{b.index:02d}", (v + slot.rest_offset).astype(np.float32),
                                                   f.astype(np.uint32), color=col, opacity=0.55, side="double"))
        if bands:
            top, bot = bands[-1], bands[0]
            axis, sign = top.axis, top.sign
            mid = (top.lo + top.hi) / 2 + slot.rest_offset
            tip = mid.copy()
            tip[axis] += sign * 2.0
            start = mid.copy()
            start[axis] = (bot.lo[axis] if sign > 0 else bot.hi[axis]) + slot.rest_offset[axis]
            slot.handles.append(sc.add_line_segments(f"{root}/layers/up", np.array([[start, tip]], np.float32),
                                                     colors=(255, 200, 0), thickness=0.12))
            slot.handles.append(sc.add_label(f"{root}/layers/up_label",
                                             "build up (dorsal)" + ("" if R is not None else " - orientation unknown, as designed"),
                                             position=tuple(tip)))

    def _draw_lab_tracks(self, slot: Slot, root: str, tr: S.TrajectoryData | None) -> None:
        sc = self.server.scene
        um_per_voxel = self._um_per_voxel(slot)
        start = self._start_xy(slot)
        for i, t in enumerate(slot.candidate.lab_tracks):
            xy = (np.asarray(t.xy_um) - np.asarray(t.xy_um)[0]) / um_per_voxel
            pts = np.column_stack([xy + start[:2], np.full(len(xy), FLOOR_LINE_Z + 0.02)])
            slot.drawn_points.append(pts)
            seg = S.polyline_segments(pts)
            if len(seg):
                slot.handles.append(sc.add_line_segments(f"{root}/lab/{i:02d}", seg.astype(np.float32),
                                                         colors=LAB_COLOUR, thickness=0.06))
                slot.handles.append(sc.add_label(f"{root}/lab/{i:02d}_label",
                                                 f"lab {t.organism} ({t.orientation})", position=tuple(pts[-1])))

    def _start_xy(self, slot: Slot) -> np.ndarray:
        """Where replays and tracks start on the floor: the shown centre of mass."""
        if slot.anim is not None:
            return slot.anim.com[0][:2].copy()
        return ((np.argwhere(slot.body > 0) + 0.5).mean(axis=0) + slot.rest_offset)[:2]

    def _voxel_size(self, slot: Slot) -> float:
        if slot.anim is not None:
            return slot.anim.voxel_size
        try:
            from pipeline.sim import load_environment

            return float(load_environment(self.env).voxel_size)
        except Exception:  # unknown env: the water preset's voxel
            return 0.05

    def _draw_transfer_runs(self, slot: Slot, root: str) -> None:
        sc = self.server.scene
        start, vs = self._start_xy(slot), self._voxel_size(slot)
        for r in slot.candidate.silico_runs:
            xy = np.asarray(r.xy_m) / vs
            pts = np.column_stack([xy - xy[0] + start, np.full(len(xy), FLOOR_LINE_Z)])
            slot.drawn_points.append(pts)
            seg = S.polyline_segments(pts)
            if len(seg):
                col = TRANSFER_COLOURS.get(r.orientation, NOISY_COLOUR)
                slot.handles.append(sc.add_line_segments(f"{root}/transfer/{r.orientation}_{r.run:02d}",
                                                         seg.astype(np.float32), colors=col, thickness=0.06))

    def legend_entries(self) -> list[tuple[tuple[int, int, int] | None, str]]:
        """What the scene's colours mean, for what is drawn now: tissues (or
        the phase-offset colour map), traces and tracks, layer bands, and the
        grid's scale."""
        shown = [s for s in (self.main, self.compare) if s.candidate is not None and s.candidate.design is not None]
        if not shown:
            return []
        # scene names below each slot's root, e.g. "com", "lab/00", "transfer/upright_01"
        names = [getattr(h, "name", "").split("/", 2)[-1] for s in shown for h in s.handles]

        def drawn(part: str) -> bool:
            return any(n == part or n.startswith(part + "/") or n.startswith(part + "_") for n in names)

        out: list[tuple[tuple[int, int, int] | None, str]] = []
        if self.g_phase.value:
            out.append((S.PHASE_MODE_PASSIVE, "passive tissue"))
            for ph, txt in ((-math.pi / 2, "−π/2"), (0.0, "0"), (math.pi / 2, "+π/2")):
                col = tuple(int(v) for v in S.phase_colour(ph))
                out.append((col, f"contractile, phase offset {txt} rad"))
        else:
            out += [(S.TISSUE_COLOURS[t], TISSUE_NAMES[t]) for t in (PASSIVE, CONTRACTILE)]
        if drawn("com"):
            out.append((COM_COLOUR, "centre-of-mass path (replay)"))
        if drawn("noisy"):
            out.append((NOISY_COLOUR, "noisy replays' paths"))
        if drawn("transfer/upright"):
            out.append((TRANSFER_COLOURS["upright"], "transfer check: upright runs"))
        if drawn("transfer/inverted"):
            out.append((TRANSFER_COLOURS["inverted"], "transfer check: inverted runs"))
        if drawn("lab"):
            out.append((LAB_COLOUR, "lab tracks (organisms)"))
        if drawn("layers"):
            out.append((S.BAND_COLOURS[0], "build layers (alternating bands)"))
        main = self.main if self.main.candidate is not None else shown[0]
        if self.g_floor.value:
            vs_mm = 1000 * self._voxel_size(main)
            out.append((None, f"grid cell = 1 voxel = {vs_mm:g} mm simulated ≈ {self._um_per_voxel(main):.0f} µm built"))
        return out

    def _draw_legend(self) -> None:
        """The colour legend in the scene: a swatch and a label per colour,
        in a column on the floor below the shown designs and their traces
        (as the default camera sees them)."""
        sc = self.server.scene
        for h in reversed(self._legend_handles):
            try:
                h.remove()
            except Exception:  # already gone on the client
                pass
        self._legend_handles, self._legend_points = [], None
        self.legend = self.legend_entries()
        if not self.legend:
            return
        pts_all = []
        for slot in (self.main, self.compare):
            if slot.body is not None:
                lo, hi = self._slot_extent(slot)
                pts_all += [lo + [slot.x_offset, 0, 0], hi + [slot.x_offset, 0, 0]]
                pts_all += [np.asarray(p) + [slot.x_offset, 0, 0] for p in slot.drawn_points]
        allp = np.concatenate([np.asarray(p, float).reshape(-1, 3) for p in pts_all])
        lo, hi = allp.min(axis=0), allp.max(axis=0)
        pts = S.legend_positions(lo, hi, len(self.legend))
        size = max(float(np.linalg.norm(hi - lo)), 4.0)
        sw = 0.035 * size
        self._legend_handles.append(sc.add_frame("/legend", show_axes=False))
        for i, ((col, text), p) in enumerate(zip(self.legend, pts)):
            if col is not None:
                self._legend_handles.append(sc.add_box(f"/legend/{i:02d}_swatch", color=col,
                                                       dimensions=(sw, sw, 0.1), position=tuple(p),
                                                       cast_shadow=False, receive_shadow=False))
            self._legend_handles.append(sc.add_label(f"/legend/{i:02d}_label", text,
                                                     position=tuple(p - S.SCREEN_LEFT_ON_FLOOR * sw),
                                                     anchor="center-left"))
        self._legend_points = pts

    def _um_per_voxel(self, slot: Slot) -> float:
        """Micrometres of the built organism per voxel: the transfer stage's
        own scale when it has one (Fig. 7.4), else the body length over the
        design's longest axis (S7.2, as the build filter does)."""
        runs = slot.candidate.silico_runs if slot.candidate is not None else []
        if runs and runs[0].um_per_m:
            return runs[0].um_per_m * self._voxel_size(slot)
        lo, hi = S.design_extent(slot.candidate.design.body)
        return self.body_length_um / float((hi - lo).max())

    def _draw_floor(self) -> None:
        sc = self.server.scene
        if not self.g_floor.value:
            sc.add_grid("/floor", visible=False)
            return
        pts = []
        for slot in (self.main, self.compare):
            if slot.body is not None:
                lo, hi = self._slot_extent(slot)
                pts += [lo + [slot.x_offset, 0, 0], hi + [slot.x_offset, 0, 0]]
                pts += [p + [slot.x_offset, 0, 0] for p in slot.drawn_points]
        if pts and self._legend_points is not None:
            pts.append(self._legend_points)
        cx, cy, size = S.floor_extent(pts)
        sc.add_grid("/floor", width=size, height=size, plane="xy", cell_size=1.0, section_size=4.0,
                    position=(cx, cy, 0.0), plane_color=(235, 235, 235), plane_opacity=0.6)

    def _frame_camera(self) -> None:
        pts_lo, pts_hi = [], []
        for slot in (self.main, self.compare):
            if slot.body is not None:
                lo, hi = self._slot_extent(slot)
                # the whole path, tracks and traces included, so nothing starts off screen
                for p in slot.drawn_points:
                    lo, hi = np.minimum(lo, p.min(axis=0)), np.maximum(hi, p.max(axis=0))
                pts_lo.append(lo + [slot.x_offset, 0, 0])
                pts_hi.append(hi + [slot.x_offset, 0, 0])
        if not pts_lo:
            return
        if self._legend_points is not None:
            pts_lo.append(self._legend_points.min(axis=0))
            pts_hi.append(self._legend_points.max(axis=0))
        pos, look = S.camera_for(np.min(pts_lo, axis=0), np.max(pts_hi, axis=0))
        self.server.initial_camera.position = pos
        self.server.initial_camera.look_at = look
        for client in self.server.get_clients().values():
            client.camera.position = pos
            client.camera.look_at = look

    # ------------------------------------------------------------- playback
    def _on_frame(self) -> None:
        if self._updating_slider:
            return
        with self._lock:
            self._apply_frame(int(self.g_frame.value))
            if not self.g_play.value and self.main.anim is not None:
                self._play_t = float(self.main.anim.t[int(self.g_frame.value) % self.main.anim.n_frames])

    def _apply_frame(self, k: int) -> None:
        for slot in (self.main, self.compare):
            if slot.anim is None or not slot.handles:
                continue
            # the compare slot is shown at the same simulated time as the main one
            kk = k if slot is self.main else slot.anim.frame_at_time(self._frame_time(k))
            kk = min(max(kk, 0), slot.anim.n_frames - 1)
            verts = slot.anim.frame_vertices(kk)
            mesh_handles = [h for h in slot.handles if "/design/" in getattr(h, "name", "")]
            for h, v in zip(mesh_handles, verts):
                h.vertices = v.astype(np.float32)
            tr = slot.trajectories.get(slot.traj_label)
            if tr is not None and tr.others:
                for h in slot.handles:
                    oid = getattr(h, "name", "").partition("/others/")[2]
                    if oid in tr.others:
                        h.points = (tr.others[oid][min(kk, tr.n_frames - 1)] / slot.anim.voxel_size).astype(np.float32)
            if slot.layers_frame is not None:
                slot.layers_frame.position = tuple(float(x) for x in slot.anim.com[kk] - slot.anim.com[0])
        if self.main.anim is not None:
            a = self.main.anim
            k = min(max(k, 0), a.n_frames - 1)
            self.g_time.content = f"t = {a.t[k]:.2f} s of {a.t[-1]:.2f} s · frame {k + 1}/{a.n_frames}" + (
                f" · {self.main.note}" if self.main.note else "")
        else:
            self.g_time.content = "t = - (no trajectory: press Simulate, or add *.trajectory.npz)"

    def _frame_time(self, k: int) -> float:
        a = self.main.anim
        return float(a.t[min(max(k, 0), a.n_frames - 1)]) if a is not None else 0.0

    def _reset_clock(self) -> None:
        self._last_tick = time.monotonic()
        a = self.main.anim
        if a is not None:
            self._play_t = float(a.t[min(int(self.g_frame.value), a.n_frames - 1)])

    def _play_loop(self) -> None:
        self._last_tick = time.monotonic()
        while not self._stop.wait(1.0 / self.fps):
            now = time.monotonic()
            dt, self._last_tick = now - self._last_tick, now
            if not self.g_play.value:
                continue
            with self._lock:
                a = self.main.anim
                if a is None or a.n_frames < 2:
                    continue
                self._play_t += dt * float(self.g_speed.value)
                if self._play_t > a.t[-1]:
                    self._play_t = float(a.t[0])  # loop
                k = a.frame_at_time(self._play_t)
                if k != int(self.g_frame.value):
                    self._updating_slider = True
                    self.g_frame.value = k
                    self._updating_slider = False
                    with self.server.atomic():
                        self._apply_frame(k)

    # ------------------------------------------------------- simulate/export
    def _simulate_async(self, noisy: int = 0) -> None:
        c = self.main.candidate
        if c is None or c.design is None:
            self.g_sim_status.content = "nothing to simulate"
            return
        self.g_sim.disabled = self.g_sim_noisy.disabled = True
        what = f"{noisy} noisy runs" if noisy else "upright + inverted"
        self.g_sim_status.content = f"simulating {_md(c.id)} {what} …"
        threading.Thread(target=self._simulate, args=(c, noisy), daemon=True).start()

    def _simulate(self, c: Candidate, noisy: int = 0) -> None:
        try:
            trajs = simulate_trajectories(c.design, env=self.env, seconds=self.sim_seconds,
                                          record_hz=self.record_hz, noisy=noisy)
            self._sim_cache.setdefault(c.key, {}).update(trajs)
            disp = {k: float(np.linalg.norm(v.com[-1, :2] - v.com[0, :2])) for k, v in trajs.items()}
            msg = (f"{len(disp)} runs, median planar displacement {np.median(list(disp.values())):.3f} m"
                   if noisy else ", ".join(f"{k}: {v:.3f} m" for k, v in disp.items()))
            self.g_sim_status.content = f"done ({msg}; includes settling)"
            if self.main.candidate is c:
                self.show(c.key)
        except Exception as exc:  # engine missing, unstable... show, do not crash the server
            log.exception("simulation failed")
            self.g_sim_status.content = f"simulation failed: {_md(str(exc))}"
        finally:
            self.g_sim.disabled = self.g_sim_noisy.disabled = False

    def _export(self, fmt: str) -> None:
        c = self.main.candidate
        if c is None or c.design is None:
            self.g_export.content = "nothing to export"
            return
        try:
            p = S.export_design(c.design, output_path(self.export_dir, f"{c.design.id}.{fmt}"))
            self.g_export.content = f"wrote `{p}` (1 unit = 1 voxel)"
            log.info("exported %s", p)
        except Exception as exc:
            self.g_export.content = f"export failed: {_md(str(exc))}"

    # ------------------------------------------------------------------ info
    def _info_markdown(self, c: Candidate) -> str:
        if c.error:
            return f"**{_md(c.id)}**: cannot be shown.\n\n⚠ {_md(c.error)}"
        d = c.design
        lines = [f"**{_md(c.id)}**" + (f" ★ {_md(c.selection_text())}" if c.selected else "")]
        if c.fallback:
            lines.append("- no design passed B1-B3, so the build filter passed this one on "
                         "(`fallback: top`); its protocol is stamped not buildable")
        lines += [f"- cycle {c.cycle if c.cycle is not None else '-'}, run {c.run if c.run is not None else '-'}",
                  f"- {d.n_voxels} voxels: {d.n_passive} passive, {d.n_contractile} contractile "
                  f"({100 * d.passive_fraction:.1f} % passive)"]
        if c.robustness_rank is not None:
            med = (f": median displacement {_metres(c.robustness_median)}" if c.robustness_median is not None
                   else "")
            mean = f", mean {_metres(c.robustness_mean)}" if c.robustness_mean is not None else ""
            lines.append(f"- robustness rank {c.robustness_rank}{med}{mean} under phase noise (S7.1)")
        for b in VERDICTS:
            v = c.verdicts.get(b)
            r = c.reasons.get(b)
            lines.append(f"- {b}: {v or 'not judged'}" + (f" — {_md(r)}" if r else ""))
        if c.reasons.get(""):
            lines.append(f"- reason: {_md(c.reasons[''])}")
        if c.rotation:
            lines.append(f"- build orientation: `{_md(c.rotation)}`")
        for row in c.structure:
            err = row.get("structural_error_um") or row.get("error_um") or row.get("structural_error")
            frac = row.get("error_fraction")
            org = row.get("organism") or row.get("image") or "organism"
            if err:
                lines.append(f"- lab {_md(org)}: structural error {err} µm" + (f" ({frac})" if frac else ""))
        for row in c.behaviour:
            disp = _float_or_none(row.get("displacement_um") or row.get("net_displacement_um"))
            if disp is not None:
                lines.append(f"- lab {_md(row.get('organism') or 'organism')} ({_md(row.get('orientation') or '-')}):"
                             f" net displacement {disp:.0f} µm")
        if c.lab_tracks:
            lines.append(f"- {len(c.lab_tracks)} lab track(s) drawn in orange")
        if c.silico_runs:
            n_up = sum(r.orientation == "upright" for r in c.silico_runs)
            disps = [r.displacement_um for r in c.silico_runs if r.displacement_um is not None]
            med = f", median displacement {np.median(disps):.0f} µm" if disps else ""
            lines.append(f"- transfer check: {n_up} upright + {len(c.silico_runs) - n_up} inverted noisy runs "
                         f"(grey / violet){med}")
        if self.main.traj_errors and self.main.candidate is c:
            lines += [f"- ⚠ {_md(e)}" for e in self.main.traj_errors.values()]
        if c.protocol_path is not None:
            lines.append(f"- protocol: `{c.protocol_path}`")
        lines.append(f"- file: `{c.path}`")
        return "\n".join(lines)


def simulate_trajectories(design: Design, env: str = "water", seconds: float | None = None,
                          record_hz: float = 30.0, noisy: int = 0, sigma: float = PHASE_NOISE_SIGMA,
                          seed: int = 1) -> dict[str, S.TrajectoryData]:
    """Replays of a design from the simulator (one batch): upright and
    inverted (S9.1), labelled ``upright (simulated)``/``inverted (simulated)``;
    with ``noisy`` > 0 instead that many noisy runs ``noisyNN (simulated)``
    (N(0, sigma^2) on contractile phases, seeds (seed, i), S9.1)."""
    from pipeline.sim import simulate
    from pipeline.viewer.prepare import noisy_phase

    if noisy:
        designs = [design.with_phase(noisy_phase(design, i, sigma, seed), id=f"{design.id}-n{i}")
                   for i in range(noisy)]
        labels = [f"noisy{i:02d} (simulated)" for i in range(noisy)]
    else:
        designs = [design, design.with_body(S.invert_body(design.body), S.invert_body(design.phase),
                                            id=f"{design.id}-inverted")]
        labels = ["upright (simulated)", "inverted (simulated)"]
    out: dict[str, S.TrajectoryData] = {}
    for label, d, res in zip(labels, designs, simulate(designs, env, seconds=seconds, record=record_hz)):
        if res.trajectory is None:
            raise RuntimeError(f"{d.id}: simulator returned no trajectory ({res.error or 'unknown'})")
        tr = res.trajectory
        out[label] = S.TrajectoryData(t=np.asarray(tr.t, float), com=np.asarray(tr.com, float),
                                      pos=np.asarray(tr.pos, float), label=label, source="simulated",
                                      body=d.body.copy())
    return out


def _on_floor(seg: np.ndarray, z: float | None = None) -> np.ndarray:
    """Line segments dropped onto (just above) the floor plane."""
    out = np.array(seg, np.float32, copy=True)
    out[..., 2] = FLOOR_LINE_Z if z is None else z
    return out


def _is_noisy(label: str) -> bool:
    """Noisy transfer-check runs (S9.1): noisy07, n7, n7-inverted..."""
    import re

    return re.match(r"^(noisy|n)\d+", label) is not None


def _traj_order(label: str) -> tuple:
    base = label.split()[0]
    return ({"upright": 0, "inverted": 1}.get(base, 2), label)


def legend_html(entries: list[tuple[tuple[int, int, int] | None, str]]) -> str:
    """The legend as a small HTML table: a colour swatch and its meaning
    per row (a row without colour is a note, e.g. the grid's scale)."""
    import html

    rows = []
    for col, text in entries:
        sw = (f'<span style="display:inline-block;width:14px;height:14px;border-radius:2px;'
              f'background:rgb({col[0]},{col[1]},{col[2]});border:1px solid #666"></span>' if col else "")
        rows.append(f'<tr><td style="padding:1px 6px 1px 0">{sw}</td>'
                    f'<td style="padding:1px 0;white-space:nowrap">{html.escape(text)}</td></tr>')
    return ('<div style="font-size:12px;line-height:16px"><b>Legend</b>'
            f'<table style="border-collapse:collapse">{"".join(rows)}</table></div>')


def _metres(x: float) -> str:
    """A simulated displacement with its unit (S5.2: metres, planar)."""
    return f"{x:.3g} m"


def _float_or_none(v: str | None) -> float | None:
    try:
        return None if v in (None, "") else float(v)
    except ValueError:
        return None


def _md(s: str) -> str:
    """Escape markdown table/emphasis characters in user text."""
    return str(s).replace("|", "\\|").replace("*", "\\*").replace("_", "\\_")
