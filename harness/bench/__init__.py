"""Timings of the generated C against numpy, CasADi and Pinocchio + Eigen (``sc-teleop bench``)."""
