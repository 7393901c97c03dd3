"""Fits to measurements: Section III, the camera (Eq. 13-14), the motion model (Eq. 5-8), sysid on runs."""
