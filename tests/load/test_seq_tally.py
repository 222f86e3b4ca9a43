"""The load test's accounting of a stream by its stamps: gaps, drops, restarts."""

from armhand.tools.load.seq_tally import SeqTally


def test_a_contiguous_stream_has_no_gaps():
    tally = SeqTally()
    for seq in range(5, 15):
        tally.see(seq, "run-a", 100.0 + seq, 100.0 + seq + 0.002)
    summary = tally.summary()
    assert (summary["received"], summary["published"], summary["gaps"], summary["missing"]) == (10, 10, 0, 0)
    assert abs(summary["age_p50_ms"] - 2.0) < 1e-6 and summary["span_s"] == 9.0


def test_jumps_count_as_gaps_with_their_missing_messages():
    tally = SeqTally()
    for seq in (1, 2, 5, 6, 10):
        tally.see(seq, "run-a", 0.0, 0.0)
    summary = tally.summary()
    assert (summary["received"], summary["published"], summary["gaps"], summary["missing"]) == (5, 10, 2, 5)


def test_a_duplicate_is_out_of_order_not_a_gap_and_a_new_run_is_a_restart():
    tally = SeqTally()
    for seq, run in ((1, "a"), (2, "a"), (2, "a"), (3, "a"), (1, "b"), (2, "b")):
        tally.see(seq, run, 0.0, 0.0)
    summary = tally.summary()
    assert summary["out_of_order"] == 1 and summary["gaps"] == 0
    assert summary["restarts"] == 1 and summary["published"] == 5  # 1..3 of run a, 1..2 of run b
