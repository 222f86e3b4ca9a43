"""`armhand bench load`: the simulated cell under subscribers and commanding clients (`run`)."""
