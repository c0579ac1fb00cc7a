"""Genetic encodings of designs (thesis S4): CPPN genomes (``cppn``), phase
offsets (``phases``) and whole genotypes with their encodings (``genotype``)."""
