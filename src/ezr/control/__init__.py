"""The controller side of the closed loop: sensor records, estimation, the DCM stabilizer.

Nothing here imports :mod:`ezr.sim`: a controller sees sensor records, never the
simulator's state.
"""
