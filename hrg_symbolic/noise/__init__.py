"""Gyro noise: the IEEE 952 terms, their simulation, the angle noise model and its estimates."""
