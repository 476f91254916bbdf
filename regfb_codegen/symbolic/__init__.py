"""Stage 2, the symbolic building blocks in CasADi: robot kinematics and dynamics, task maps,
region functions, potentials and the matching of reaching regions to the desired ones.
"""
