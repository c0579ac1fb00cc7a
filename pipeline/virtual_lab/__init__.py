"""A virtual lab: realistic stand-ins for what the lab sends back (thesis
S9), made from a design. There are no public xenobot pictures or tracks, so
tests and the shipped sample data (``lab_data/``, marked SYNTHETIC with the
seed) come from here. Nothing in the transferability filter may depend on
how these are made."""
