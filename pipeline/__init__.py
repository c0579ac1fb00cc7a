"""xenoloop: the xenobot design-manufacture loop (Kriegman 2020, chapter 7)."""

__version__ = "0.1.0"
