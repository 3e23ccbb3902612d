"""The 1-DOF reference rig: a capstan-driven vertical slider for the sampled-wall Z-width."""
