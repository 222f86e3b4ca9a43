"""The benchmark functions run and report what they measured (a smoke test, not a timing test)."""

from armhand.kinematics.bench import format_rows, run_kinematics_bench


def test_bench_rows():
    rows = run_kinematics_bench(sizes=(1, 50), min_time=0.002, rounds=2)
    ours = [r for r in rows if not r["peer"]]
    assert {(r["operation"], r["N"]) for r in ours} == {("fk", 1), ("ik", 1), ("fk", 50), ("ik", 50)}
    for r in rows:
        assert r["poses_per_s"] > 0 and abs(r["us_per_pose"] * r["poses_per_s"] - 1e6) < 1e-3 * 1e6
    assert "poses/s" in format_rows(rows)
