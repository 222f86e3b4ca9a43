"""Controller refusals and line failures, as the contract's refusal codes.

A `QeR<no.>` answer becomes `busy` or `not_ready` where the number means exactly that
(and the message says what to do), else `device_error` with the number and the
controller's own text (ERRORMES). Line failures become `not_ready` (nothing was sent) or
`timeout` (sent, but no answer: the outcome is unknown)."""

from __future__ import annotations

from armhand.arm.server.line import Answer, GarbledAnswer
from armhand.runtime import Refused
from armhand.runtime.device_link import NotConnected
from armhand.runtime.device_server import DeviceRefused
from armhand.runtime.serial_link import SerialTimeout

__all__ = ["BUSY_RUNNING", "CANNOT_EXECUTE_DURING_ALARM", "OPERATION_DISABLED", "SERVO_OFF",
           "controller_refusal", "line_failure"]

# The CR1's error numbers seen in practice
CANNOT_EXECUTE_DURING_ALARM = 5600
SERVO_OFF = 5630
BUSY_RUNNING = 5640
OPERATION_DISABLED = 6020


def controller_refusal(answer: Answer, text: str, pending_alarm: str = "") -> DeviceRefused:
    """The refusal for a `QeR<no.>` answer; `text` is ERRORMES<no.>'s, `pending_alarm`
    describes the alarm the controller holds (for 5600). The controller's error number goes
    into the `error` event as `no`."""
    no = answer.reply.error_no or 0
    said = f"{no}" + (f" {text}" if text else "")
    sent = answer.text
    if no == BUSY_RUNNING:
        return DeviceRefused("busy", f"the controller refused {sent}: a move is running ({said}); "
                                     "send mode 'now' to pre-empt it or 'wait' to queue after it", no=no)
    if no == OPERATION_DISABLED:
        return DeviceRefused("not_ready", f"the controller refused {sent}: operation disabled ({said}); "
                                          "send cntl on first to take the operation right", no=no)
    if no == SERVO_OFF:
        return DeviceRefused("not_ready", f"the controller refused {sent}: the servo is off ({said}); "
                                          "send servo on first", no=no)
    if no == CANNOT_EXECUTE_DURING_ALARM:
        alarm = f" (pending: {pending_alarm})" if pending_alarm else ""
        return DeviceRefused("not_ready", f"the controller refused {sent}: an alarm is pending{alarm} ({said}); "
                                          "send reset first", no=no)
    return DeviceRefused("device_error", f"the controller refused {sent} with error {said}", no=no)


def line_failure(error: Exception, what: str, *, sent: bool) -> Refused:
    """The refusal for a failed exchange. `sent` says whether bytes may have left."""
    if isinstance(error, NotConnected):
        return Refused("not_ready", f"the CR1 is not connected ({error}); {what} was not sent")
    if isinstance(error, SerialTimeout):
        outcome = "it may or may not have been executed" if sent else "nothing was executed"
        return Refused("timeout", f"the controller did not answer {what} in time; {outcome}")
    if isinstance(error, GarbledAnswer):
        return Refused("device_error", f"the controller's answer to {what} was unreadable: {error}")
    raise error
