"""The 7-DoF rearrangement domain (paper Sec. VI): a Franka Panda and four tables in pybullet."""
