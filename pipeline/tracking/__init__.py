"""Tracks from the lab's own videos (thesis S9.1), in place of the
commercial tracker the paper used: ``video`` reads and writes videos,
``tracker`` finds the organism frame by frame, ``output`` writes the
track CSV, error records and the overlay for the lab."""
