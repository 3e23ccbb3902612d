"""Frequency-domain analyses of a scenario: the linearised plant (:mod:`.linearize`)."""
