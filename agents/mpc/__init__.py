"""Explicit/implicit pedestrian MPC solver core (paper eq. 1-8), built once in CasADi."""
