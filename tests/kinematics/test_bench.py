"""The benchmark functions run and report what they measured (a smoke test, not a timing test)."""

from armhand.tools.bench.kinematics import format_rows, run_kinematics_bench
from armhand.tools.peer_kinematics import PEER_PACKAGES


def test_bench_rows():
    rows = run_kinematics_bench(sizes=(1, 50), min_time=0.002, rounds=2)
    ours = [r for r in rows if not r["peer"]]
    assert {(r["operation"], r["N"]) for r in ours} == {("fk", 1), ("ik", 1), ("fk", 50), ("ik", 50)}
    for r in rows:
        if r["measured"]:
            assert r["poses_per_s"] > 0 and abs(r["us_per_pose"] * r["poses_per_s"] - 1e6) < 1e-3 * 1e6
        else:
            assert r["note"]
    for r in rows:
        if r["peer"] and r["measured"]:
            mine = next(o for o in ours if (o["operation"], o["N"]) == (r["operation"], r["N"]))
            assert abs(r["x_armhand"] - mine["poses_per_s"] / r["poses_per_s"]) < 1e-9
            assert r["check"].startswith("agrees")
    # Every peer is either timed or named with the reason it is not.
    assert {r["implementation"] for r in rows if r["peer"]} == set(PEER_PACKAGES)
    assert "poses/s" in format_rows(rows)
