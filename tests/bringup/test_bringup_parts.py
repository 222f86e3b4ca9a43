"""The bring-up tools' parts on their own: the terminal's key decoding, the calibration line
fitted from marks, the calibration file and cell file edits, and the refusal to run without a
terminal."""

from __future__ import annotations

import subprocess
import tomllib

import pytest

from armhand.client.cli.pose_file import PoseFileError, save_pose
from armhand.hand.calibrate.calibration_writer import Calibrated, CalibrationWriteError, calibrated_text
from armhand.hand.calibrate.marks import LOWER, NINETY, UPPER, ZERO, FitError, ServoLine, ServoMarks, fit_line
from armhand.hand.calibration_file import calibration_from_mapping
from armhand.hand.joint_matrix import JointId
from armhand.runtime.terminal import KeyDecoder
from tests.bringup.hand_setup import packaged_text
from tests.bringup.pty_terminal import CLI

# -- keys -----------------------------------------------------------------------------------


def test_keys_are_named_and_sequences_split_across_reads_are_joined():
    decoder = KeyDecoder()
    assert decoder.feed(b"+-\x1b[C\x1b[D\x1bOA\r\x7f x") == ["+", "-", "right", "left", "up", "enter", "backspace",
                                                             " ", "x"]
    assert decoder.feed(b"a\x1b[") == ["a"]          # the arrow's end is still on its way
    assert decoder.feed(b"B") == ["down"]
    assert decoder.feed(b"\x1b") == []               # Esc, or the start of a sequence
    assert decoder.feed(b"q") == ["esc", "q"]
    assert decoder.feed(b"\x1b[15~\x1b[3~\x01") == ["delete"]  # F5 and Ctrl-A mean nothing here


# -- the calibration line -------------------------------------------------------------------


def marks_of(line: tuple[float, float], *angles: float) -> ServoMarks:
    a, b = line
    marks = ServoMarks(-20, 120)
    for angle in angles:
        marks.mark_angle(angle, round(a - (a - b) / 90 * angle))
    return marks


def test_the_line_comes_back_from_the_ends_and_zero_or_from_any_two_angles():
    line = fit_line(marks_of((2100, 1050), -20, 0, 120))
    assert (line.pulse_at_0_us, round(line.pulse_at_90_us)) == (2100, 1050) and line.worst_off_deg < 0.05
    without_zero = fit_line(marks_of((2800, 1630), 90, 120))   # the little finger's q2: 0 deg is out of reach
    assert round(without_zero.pulse_at_0_us) == 2800 and round(without_zero.pulse_at_90_us) == 1630
    typed = marks_of((1300, 300), -20, 0, 65)                   # index q2: its upper end is out of reach
    typed.unreachable(UPPER)
    assert set(typed.typed) == {65} and "upper end (120 deg) out of reach" in typed.describe()
    assert round(fit_line(typed).pulse_at_90_us) == 300


def test_the_fit_refuses_too_few_equal_or_misplaced_marks():
    one = marks_of((2100, 1050), 0)
    with pytest.raises(FitError, match=r"two known angles at least .* mark also lower end or 90 deg or upper end"):
        fit_line(one)
    same = ServoMarks(-20, 120)
    same.mark(ZERO, 1500)
    same.mark(NINETY, 1500)
    with pytest.raises(FitError, match="at least one mark is not where its angle is"):
        fit_line(same)
    swapped = marks_of((2100, 1050), 0, 90)
    swapped.mark(LOWER, 1050 - 233)  # the lower end marked where the upper one is
    with pytest.raises(FitError, match="do not lie on one line"):
        fit_line(swapped)
    with pytest.raises(ValueError, match="outside the joint's mechanical range"):
        ServoMarks(-90, 30).mark_angle(45, 1000)
    assert not ServoMarks(-90, 30).applies(NINETY) and ServoMarks(-60, 90).applies(ZERO)


# -- the calibration file -------------------------------------------------------------------


def calibrated(a: float, b: float) -> Calibrated:
    return Calibrated(ServoLine(a, b, 0.0), "zero at ... us")


def test_the_file_keeps_everything_but_the_calibrated_pulses():
    base = packaged_text()
    text, home = calibrated_text(base, {JointId(1, 3): calibrated(2080, 1041.6)}, stamp="2026-01-01")
    assert home == []
    before, after = tomllib.loads(base), tomllib.loads(text)
    changed = [n for n, (x, y) in enumerate(zip(before["joint"], after["joint"], strict=True)) if x != y]
    assert changed == [1] and after["joint"][1]["pulse_at_0_us"] == 2080 and after["joint"][1]["pulse_at_90_us"] == 1042
    assert {k: v for k, v in after.items() if k != "joint"} == {k: v for k, v in before.items() if k != "joint"}
    assert [line for line in base.splitlines() if line.startswith("#")] == \
        [line for line in text.splitlines() if line.startswith("#") and not line.startswith("# calibrated")]
    assert text.count("# calibrated 2026-01-01: zero at ... us") == 1
    again, _ = calibrated_text(text, {JointId(1, 3): calibrated(2090, 1040)}, stamp="2026-02-02")
    assert "# calibrated 2026-01-01" not in again and again.count("# calibrated 2026-02-02") == 1


def test_a_home_posture_out_of_the_new_range_is_moved_into_it():
    # The little finger's q2 at 35 deg (the open hand) needs 2345 us with this line; its SG90 stops at 2400 us,
    # so a line that puts 2400 us at 40 deg leaves 35 deg out of reach.
    base = packaged_text()
    if "[home]" not in base:
        pytest.skip("this calibration file has no [home] posture")
    text, home = calibrated_text(base, {JointId(4, 2): calibrated(2400 + 40 * 13, 2400 - 50 * 13)}, stamp="x")
    assert len(home) == 1 and "finger 4 (little) q2: 35 deg is outside its usable range 40.0..120.0 deg" in home[0]
    calibration = calibration_from_mapping(tomllib.loads(text))
    assert calibration.home_deg[1, 3] == 40.0


def test_a_file_laid_out_otherwise_is_refused():
    entry = '{ finger = 1, joint = 2, channel = 15, pulse_at_0_us = 1300, pulse_at_90_us = 300, servo = "sg90" }'
    inline = packaged_text().split("[[joint]]")[0] + f"joint = [{entry}]\n"
    with pytest.raises(CalibrationWriteError, match=r"edits files laid out as talos_hand\.toml"):
        calibrated_text(inline, {JointId(1, 2): calibrated(1300, 300)}, stamp="x")


# -- the cell file's poses ------------------------------------------------------------------

CELL = """# the cell
[arm]
tool = "handhub"

[poses]
# joints or a vector
home = { q = [0.0, 0.0, 90.0, 0.0, 0.0, 0.0] }
ready = { q = [0.0, 30.0, 100.0, 0.0, 45.0, 0.0] }   # off the singularity

# shapes follow
[shapes]
open = [[0, 0, 0, 0, 0], [0, 0, 0, 35, 0], [0, 0, 0, 0, 0], [0, 0, 0, 0, 0]]
"""


def test_a_pose_is_added_in_poses_or_replaces_its_line(tmp_path):
    path = tmp_path / "cell.toml"
    path.write_text(CELL)
    assert save_pose(path, "taught", [1, 2, 3, 4, 5, 6.12345], "pose [..] FL1 7") == "added"
    text = path.read_text()
    assert ("ready = { q = [0.0, 30.0, 100.0, 0.0, 45.0, 0.0] }   # off the singularity\n"
            "taught = { q = [1.000, 2.000, 3.000, 4.000, 5.000, 6.123] }  # pose [..] FL1 7\n\n# shapes follow") in text
    assert save_pose(path, "ready", [0, 31, 100, 0, 45, 0]) == "replaced"
    data = tomllib.loads(path.read_text())
    assert data["poses"]["ready"] == {"q": [0, 31, 100, 0, 45, 0]} and data["shapes"]["open"][1][3] == 35
    assert path.read_text().count("# off the singularity") == 0 and "# the cell" in path.read_text()

    bare = tmp_path / "bare.toml"
    bare.write_text('[arm]\ntool = "handhub"')
    save_pose(bare, "p1", [0, 0, 90, 0, 0, 0])
    assert tomllib.loads(bare.read_text()) == {"arm": {"tool": "handhub"}, "poses": {"p1": {"q": [0, 0, 90, 0, 0, 0]}}}


def test_a_pose_that_cannot_be_written_safely_is_refused(tmp_path):
    path = tmp_path / "cell.toml"
    split = CELL.replace("home = { q = [0.0, 0.0, 90.0, 0.0, 0.0, 0.0] }\n", "") + \
        "[poses.home]\nq = [0.0, 0.0, 90.0,\n     0.0, 0.0, 0.0]\n"  # a pose as a table of its own
    path.write_text(split)
    with pytest.raises(PoseFileError, match="nothing saved"):
        save_pose(path, "home", [0, 0, 90, 0, 0, 0])
    assert path.read_text() == split
    with pytest.raises(PoseFileError, match="not a pose name"):
        save_pose(path, "a.b", [0] * 6)


# -- no terminal ------------------------------------------------------------------------------


@pytest.mark.parametrize("command", [["hand", "calibrate", "--out", "x.toml"], ["arm", "jog"]])
def test_the_tools_need_a_terminal(command, tmp_path):
    result = subprocess.run([*CLI, *command], stdin=subprocess.DEVNULL, capture_output=True, text=True, timeout=60,
                            cwd=tmp_path)
    assert result.returncode == 2 and "interactive: run it in a terminal" in result.stderr
