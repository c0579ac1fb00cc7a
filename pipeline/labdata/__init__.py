"""Strict reader for what comes back from the lab (thesis S9; layout in
``lab_data/README.md``)."""

from pipeline.labdata.loader import (LabData, LabFileError, LabImage, Organism, Track,
                                     load_cycle, load_organism, read_image, read_track)

__all__ = ["LabData", "LabFileError", "LabImage", "Organism", "Track", "load_cycle",
           "load_organism", "read_image", "read_track"]
