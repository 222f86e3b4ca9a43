"""The simulator's own MELFA parser (independent of the driver's encoder)."""

from __future__ import annotations

import pytest

from armhand.arm.simulator.melfa_syntax import (
    ArcStatement,
    Assignment,
    FrameStatement,
    Literal,
    MelfaSyntaxError,
    MoveStatement,
    Name,
    Product,
    Request,
    SpeedStatement,
    parse_request,
    parse_statement,
)


def test_request_framing():
    assert parse_request("1;1;CNTLON") == Request(1, 1, "CNTLON", "")
    assert parse_request("1;9;PPOSF") == Request(1, 9, "PPOSF", "")
    assert parse_request("1;1;ERRORMES5640") == Request(1, 1, "ERRORMES", "5640")
    assert parse_request("1;1;ERROR") == Request(1, 1, "ERROR", "")
    assert parse_request("1;1;EXECMOV P1") == Request(1, 1, "EXEC", "MOV P1")


@pytest.mark.parametrize("line", ["", "CNTLON", "1;CNTLON", "a;1;CNTLON", "2;1;CNTLON", "1;1;CNTLONX",
                                  "1;1;NOPE", "1;1;" + "X" * 260])
def test_bad_requests(line):
    with pytest.raises(MelfaSyntaxError):
        parse_request(line)


def test_statements_of_the_subset():
    assert parse_statement("P1=(300.000,-100.000,400.000,180.000,0.000,180.000)(7,0)") == Assignment(
        Name("P1"), Literal((300.0, -100.0, 400.0, 180.0, 0.0, 180.0), 7, 0))
    assert parse_statement("P0=P_CURR") == Assignment(Name("P0"), Name("P_CURR"))
    assert parse_statement("J0=J_CURR") == Assignment(Name("J0"), Name("J_CURR"))
    assert parse_statement("P2=P1*P3") == Assignment(Name("P2"), Product(Name("P1"), Name("P3")))
    assert parse_statement("MOV P_CURR*P9") == MoveStatement("MOV", Product(Name("P_CURR"), Name("P9")))
    assert parse_statement("MVS P1") == MoveStatement("MVS", Name("P1"))
    assert parse_statement("MOV J1") == MoveStatement("MOV", Name("J1"))
    assert parse_statement("MVR2 P1,P2,P3") == ArcStatement("MVR2", (Name("P1"), Name("P2"), Name("P3")))
    assert parse_statement("MVC P1,P2*(0,0,1,0,0,0),P3").points[1] == Product(
        Name("P2"), Literal((0.0, 0.0, 1.0, 0.0, 0.0, 0.0), None, None))
    assert parse_statement("SPD 400") == SpeedStatement("SPD", (400.0,))
    assert parse_statement("ACCEL 60,70") == SpeedStatement("ACCEL", (60.0, 70.0))
    assert parse_statement("ACCEL") == SpeedStatement("ACCEL", (100.0, 100.0))
    assert parse_statement("TOOL P_NTOOL") == FrameStatement("TOOL", Name("P_NTOOL"))
    assert parse_statement("base p9") == FrameStatement("BASE", Name("P9"))  # case-insensitive


@pytest.mark.parametrize("text", [
    "MOVP1", "MOV", "MOV P1,P2", "MVR P1,P2", "SPD", "SPD 1,2", "OVRD x", "ACCEL 1,2,3",
    "P1=(1,2,3,4,5)", "P1=(1,2,3,4,5,6,7)", "P1=(1e3,0,0,0,0,0)", "P1=(inf,0,0,0,0,0)",
    "P1=(0,0,0,0,0,0)(8,0)", "P1=(0,0,0,0,0,0)(1)", "P1=(0,0,0,0,0,0)(1.5,0)", "P1=P2*P3*P4",
    "M1=P1", "P1=", "P=P1", "PTOOLONGNAME=P1", "MOV P1 junk", "GOTO 10",
])
def test_statements_outside_the_subset(text):
    with pytest.raises(MelfaSyntaxError):
        parse_statement(text)
