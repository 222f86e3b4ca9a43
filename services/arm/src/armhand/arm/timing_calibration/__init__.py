"""`armhand calibrate arm-timing`: fitting the motion model's timing on a connected CR1.

line (the serial line held alone, answers timed), plan (the moves), runner (one move and
what the controller said), session (the whole calibration), report (tables and JSON). The
fit itself is kinematics' `armhand.kinematics.motion.timing_fit`.
"""
