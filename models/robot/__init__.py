"""The NAO itself: published facts, the joint table and postures, kinematics, and the one
body description that writes URDF (PyBullet) and MJCF (MuJoCo)."""
