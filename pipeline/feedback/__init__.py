"""Constraints fed back from the transferability filter to the next design
cycle (thesis Fig. 7.1, S6)."""
