"""What the user marks on one servo, and the calibration line fitted through the marks.

A mark is a pulse width at which the user saw the joint at a known angle: its two mechanical
ends (the finger model's limits, e.g. -20 and 120 deg for a finger's q2), its zero (the
finger straight) and, where zero is out of the servo's reach, its right angle. Some of these
lie outside the servo's pulse range on a real hand (the lab's index q2 would need 300 us at
90 deg); the user then says the end is out of reach, and marks the joint at another angle
they can read (with a protractor, or by a square), typed in: the further apart the marks, the
better the line. The lab's thumb q1 reaches neither end nor 90 deg with its HS-225BB.

The line is the lab's calibration formula, `pw = a - (a - b) / 90 * q`: a = pulse at 0 deg,
b = pulse at 90 deg. With the zero marked, a is that mark (where the user put the finger
straight) and the slope is the least-squares fit of the other marks through it; without it,
a least-squares line through all marks. Pure: no I/O."""

from __future__ import annotations

from dataclasses import dataclass, field

__all__ = ["MARKS", "FitError", "MarkKind", "ServoLine", "ServoMarks", "fit_line"]

# Marks further than this off the fitted line make the fit refused: one of them is at the
# wrong place (an end marked at the other end, or marked before the finger got there).
REFUSE_OFF_DEG = 10.0
# Further than this: written, with a warning (real servos are only roughly linear).
WARN_OFF_DEG = 3.0


@dataclass(frozen=True)
class MarkKind:
    key: str          # its name in messages and in the file's comment
    label: str        # what the user sees
    end: bool = False  # a mechanical end (may be out of reach)


LOWER = MarkKind("lower", "lower end", end=True)
ZERO = MarkKind("zero", "zero")
NINETY = MarkKind("ninety", "90 deg")
UPPER = MarkKind("upper", "upper end", end=True)
MARKS = (LOWER, ZERO, NINETY, UPPER)


class FitError(ValueError):
    """The marks do not define a calibration line; the sentence says which marks to make."""


@dataclass(frozen=True)
class ServoLine:
    pulse_at_0_us: float
    pulse_at_90_us: float
    worst_off_deg: float  # the largest distance of a mark from the line, in degrees

    @property
    def us_per_deg(self) -> float:
        return (self.pulse_at_90_us - self.pulse_at_0_us) / 90.0

    def angle(self, pulse_us: float) -> float:
        return (pulse_us - self.pulse_at_0_us) / self.us_per_deg


@dataclass
class ServoMarks:
    """The marks of one joint: `lo_deg`, `hi_deg` are its mechanical limits."""

    lo_deg: float
    hi_deg: float
    pulses: dict[str, int] = field(default_factory=dict)      # mark key -> pulse, us
    out_of_reach: set[str] = field(default_factory=set)       # end keys the servo cannot reach
    typed: dict[float, int] = field(default_factory=dict)     # an angle the user typed -> pulse, us

    def angle_of(self, kind: MarkKind) -> float:
        return {"lower": self.lo_deg, "zero": 0.0, "ninety": 90.0, "upper": self.hi_deg}[kind.key]

    def applies(self, kind: MarkKind) -> bool:
        """Zero and 90 deg are marks only where the joint's mechanical range contains them
        (a thumb q2 ends at 30 deg); they also must differ from an end."""
        if kind.end:
            return True
        angle = self.angle_of(kind)
        return self.lo_deg < angle < self.hi_deg

    def mark(self, kind: MarkKind, pulse_us: int) -> None:
        self.pulses[kind.key] = pulse_us
        self.out_of_reach.discard(kind.key)

    def mark_angle(self, angle_deg: float, pulse_us: int) -> MarkKind | None:
        """A mark at a typed angle: the named mark when the angle is one (0 is the zero),
        else a typed one (returns None). ValueError outside the mechanical range."""
        if not self.lo_deg <= angle_deg <= self.hi_deg:
            raise ValueError(f"{angle_deg:g} deg is outside the joint's mechanical range "
                             f"{self.lo_deg:g}..{self.hi_deg:g} deg")
        for kind in MARKS:
            if self.applies(kind) and self.angle_of(kind) == angle_deg:
                self.mark(kind, pulse_us)
                return kind
        self.typed[angle_deg] = pulse_us
        return None

    def unreachable(self, kind: MarkKind) -> None:
        self.pulses.pop(kind.key, None)
        self.out_of_reach.add(kind.key)

    def clear(self) -> None:
        self.pulses.clear()
        self.out_of_reach.clear()
        self.typed.clear()

    def points(self) -> list[tuple[float, int]]:
        """(angle, pulse) of every mark made."""
        named = [(self.angle_of(kind), self.pulses[kind.key]) for kind in MARKS if kind.key in self.pulses]
        return named + sorted(self.typed.items())

    def describe(self) -> str:
        """The marks in words, for the file's comment and the report."""
        parts = []
        for kind in MARKS:
            where = f"{self.angle_of(kind):g} deg"
            if kind.key in self.pulses:
                parts.append(f"{kind.label} ({where}) at {self.pulses[kind.key]} us")
            elif kind.key in self.out_of_reach:
                parts.append(f"{kind.label} ({where}) out of reach")
        parts.extend(f"{angle:g} deg at {pulse} us" for angle, pulse in sorted(self.typed.items()))
        return ", ".join(parts) or "no marks"


def fit_line(marks: ServoMarks) -> ServoLine:
    """The calibration line through the marks; FitError says what is missing or wrong."""
    points = marks.points()
    angles = {angle for angle, _ in points}
    if len(angles) < 2:
        wanted = [kind.label for kind in MARKS if marks.applies(kind) and kind.key not in marks.pulses
                  and kind.key not in marks.out_of_reach]
        raise FitError(f"mark the joint at two known angles at least (now: {marks.describe()}); "
                       f"mark also {' or '.join([*wanted, 'an angle you can read (a)'])}")
    if "zero" in marks.pulses:
        a = float(marks.pulses["zero"])
        others = [(q, p) for q, p in points if q != 0.0]
        slope = sum(q * (p - a) for q, p in others) / sum(q * q for q, _ in others)
    else:
        n = len(points)
        mean_q = sum(q for q, _ in points) / n
        mean_p = sum(p for _, p in points) / n
        slope = (sum((q - mean_q) * (p - mean_p) for q, p in points)
                 / sum((q - mean_q) ** 2 for q, _ in points))
        a = mean_p - slope * mean_q
    if abs(slope) < 1.0:  # less than 1 us a degree: the marks are (nearly) the same pulse
        raise FitError(f"the marks are {abs(slope) * 90:.0f} us apart over 90 deg: a servo moves about "
                       f"1000 us over 90 deg, so at least one mark is not where its angle is ({marks.describe()})")
    worst = max(abs((p - a) / slope - q) for q, p in points)
    line = ServoLine(a, a + 90.0 * slope, worst)
    if worst > REFUSE_OFF_DEG:
        raise FitError(f"the marks do not lie on one line: one is {worst:.0f} deg off it ({marks.describe()}); "
                       "clear the marks (c) and mark again")
    return line
