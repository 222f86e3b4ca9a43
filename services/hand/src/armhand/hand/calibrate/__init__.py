"""`armhand hand calibrate`'s parts: the marks and the fitted line (marks), the hand server
link with its lease (hand_link), the interactive servo-by-servo session (session, texts) and
the file writer (calibration_writer)."""
