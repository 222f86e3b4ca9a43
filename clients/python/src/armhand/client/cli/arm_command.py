"""`armhand arm ...`: one-shot arm commands, named like the MATLAB toolbox's. The subcommands
come from the arm's command set (`armhand.schemas.arm.ARM`); this module says how the replies
that deserve more than `ok  field = value` are printed."""

from __future__ import annotations

from typing import Any

from armhand.client.cli.cli_support import fmt, print_matrix
from armhand.client.cli.device_commands import DeviceCli
from armhand.schemas.arm import ARM, FlagReply, JointsReply, MoveReply, PositionReply, StatusReply, WaitStopReply

HELP = "one-shot arm commands (MOV, MVS, SPD, GETPOSITION, ...)"
DESCRIPTION = """One-shot commands to the arm server (`armhand serve arm`), as the toolbox's: one
subcommand per op of the arm's contract (`armhand arm OP --help` explains one).

  armhand arm cntl on                              CNTL: take the operation right
  armhand arm servo on
  armhand arm tool 0 0 120 0 0 0                   TOOL (zeros or P_NTOOL reset it); base likewise
  armhand arm set-position P0 --current            P0 = the current pose
  armhand arm set-position P1 300 0 400 180 0 180 --flag 7
  armhand arm set-joints J1 0 30 100 0 45 0
  armhand arm mvj 0 30 100 0 45 0                  joint move (or a J variable)
  armhand arm mov 300 0 400 180 0 180 --flag 7 --mode wait
  armhand arm mov P1                               (also P1*P3, 16 numbers for a 4x4)
  armhand arm mov 300 0 400 180 0 180 --prefix lab2 --json
  armhand arm mvs P1 --mode now
  armhand arm mvt 0 0 50 0 0 0 --straight          relative to the tool frame
  armhand arm mvc P1 P2 P3                         (also mvr, mvr2, mvr3; a pose in quotes:
                                                    "300 0 400 180 0 180", or commas)
  armhand arm spd 200 | ovrd 50 | jovrd 60 | accel 60 70
  armhand arm wait-stop | get-state | get-position | get-flag | get-joints | stop | reset
  armhand arm state                                the latest published ArmState

A move without --mode is refused (busy) while the arm moves; --mode now stops the running
move first, --mode wait queues after it. Options go before or after the op.

Exit status: 0 done, 1 refused (the reason on stderr), 2 bad arguments, 3 no arm server
reachable or not allowed (`forbidden`), 4 no reply in time."""

FL1_NAMES = ("LBF", "LBN", "LAF", "LAN", "RBF", "RBN", "RAF", "RAN")


def _posture(flag: Any) -> str:
    return f"{flag} ({FL1_NAMES[flag]})" if isinstance(flag, int) and 0 <= flag < 8 else str(flag)


def _accepted(reply: MoveReply) -> None:
    print("accepted" + ("" if reply.predicted_s is None else f": predicted {reply.predicted_s:.2f} s"))


def _position(reply: PositionReply) -> None:
    print(f"pose = {fmt(reply.pose)}  FL1 = {_posture(reply.flag)}")
    print("T =")
    print_matrix(reply.T)


def _flag(reply: FlagReply) -> None:
    print(f"FL1 = {_posture(reply.flag)}")


def _joints(reply: JointsReply) -> None:
    print(f"q = {fmt(reply.q)}")


def _status(reply: StatusReply) -> None:
    print(f"servo {'on' if reply.servo else 'off'}, {'stopped' if reply.stopped else 'moving'}, "
          f"control {'on' if reply.control else 'off'}")


def _stopped(reply: WaitStopReply) -> None:
    took = reply.duration_s
    print("stopped" + ("" if took is None else f" (the move took about {took:.2f} s)") + f"; q = {fmt(reply.q)}")


def print_state(state: dict[str, Any]) -> None:
    flags = " ".join(f for f in ("connected", "control", "servo", "moving") if state.get(f)) or "-"
    print(f"[{flags}]")
    print(f"q    = {fmt(state.get('q'))}")
    print(f"pose = {fmt(state.get('pose'))}  FL1 = {_posture(state.get('flag'))}")
    print(f"ovrd = {state.get('ovrd')}  jovrd = {state.get('jovrd')}  spd = {fmt(state.get('spd'))}  "
          f"accel = {state.get('accel')}")
    print(f"tool = {fmt(state.get('tool'))}  base = {fmt(state.get('base'))}")
    alarm = state.get("alarm")
    if alarm:
        print(f"ALARM {alarm.get('no')}: {alarm.get('message')}")


CLI = DeviceCli(
    ARM,
    formatters={MoveReply: _accepted, PositionReply: _position, FlagReply: _flag, JointsReply: _joints,
                StatusReply: _status, WaitStopReply: _stopped},
    print_state=print_state,
)
add_arguments = CLI.add_arguments
run = CLI.run
