"""The tests' independent ground truth for regions (shares no code with beamfilter.geometry)."""
