"""The 7-DoF rearrangement domain (paper, Section "Experimental Results"): a Franka Panda and
four tables in pybullet."""
