"""Behavioural transfer (thesis S9.1, Fig. 7.4): lab tracks vs noisy
simulations, upright and inverted, and the three statistical tests."""
