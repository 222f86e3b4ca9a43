"""`armhand bench arm` on a short run: every row is there and the parts add up (the speed
figures themselves are the bench's to print, not a test's to time)."""

from __future__ import annotations

from armhand.tools.bench.arm import format_rows, run_arm_bench


def test_arm_bench_rows_add_up():
    rows = run_arm_bench(idle_s=0.5, n=2, moves=1, moving_s=0.0)  # the moving rate: the bench's own runs
    by_name = {r["what"]: r for r in rows}
    idle = by_name["ArmState / s, idle (DSTATE; JPOSF once a second)"]
    assert 0 < idle["measured"] <= idle["reference"] * 1.05  # never faster than the line allows
    for op in ("ovrd (EXECOVRD 100)", "get_state (DSTATE)", "get_joints (JPOSF)"):
        reply = by_name[f"{op}, line free: request -> reply"]
        assert reply["measured"] >= reply["reference"]  # a reply needs the wire time at least
        inside = by_name[f"{op}, line free: in the server"]["measured"]
        off_line = by_name[f"{op}, line free: Zenoh + server"]["measured"]
        # The server's own time is part of the time off the wire, never all of it (Zenoh).
        assert 0 < inside < off_line
    move_reply = by_name["mvj (JAH1 + MOV JAH1), line free: request -> reply"]
    assert move_reply["measured"] >= move_reply["reference"]
    inside = by_name["mvj, line free: in the server"]
    assert 0 < inside["measured"] < by_name["mvj (JAH1 + MOV JAH1), line free: Zenoh + server"]["measured"]
    assert inside["reference"] == 2.0  # the goal the row is read against
    assert "mvj, line free: in the server" in format_rows(rows)
