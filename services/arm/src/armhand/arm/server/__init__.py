"""The arm device server: the CR1's line, its poller and the arm's ops on the device-server
skeleton (`armhand.runtime.device_server`)."""

from armhand.arm.server.device import ArmServer

__all__ = ["ArmServer"]
