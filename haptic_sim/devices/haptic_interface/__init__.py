"""The redundant haptic interface of the thesis (Delta on a crank lift, 4 motors)."""
