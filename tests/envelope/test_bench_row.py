"""The envelope benchmark rows run and say what they measured (a smoke test, not a timing test)."""

from armhand.tools.bench.kinematics import ENVELOPE_GOAL_MS, format_envelope_rows, run_envelope_bench


def test_envelope_bench_rows():
    rows = run_envelope_bench(calls=5)
    assert [r["move"].split()[0] for r in rows] == ["MVS", "MVS", "MVJ", "MOV"]
    for r in rows:
        assert r["postures"] == 2 and r["path_points"] >= 2 and 0.0 < r["p50_ms"] <= r["p99_ms"]
        assert r["goal_ms"] == ENVELOPE_GOAL_MS
    table = format_envelope_rows(rows)
    assert "p99 ms" in table and "MVS 100 mm, well clear" in table
