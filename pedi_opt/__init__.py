"""pedi_opt: plan a humanoid's impulsive kick of a ball to a 3D goal.

After Cisneros, Yokoi and Yoshida, "Impulsive pedipulation of a spherical object
for reaching a 3D goal position". Units are SI throughout (m, kg, s, N, rad).
"""

__version__ = "0.1.0"
