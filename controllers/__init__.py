"""Discrete-time controllers. They see sampled sensor readings and time only (never the
plant's state) and return motor current references; nothing here imports MuJoCo."""
