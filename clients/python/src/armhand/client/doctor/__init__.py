"""`armhand doctor`'s checks, one concern a module: which serial port is which device
(ports, raw_port, probe, port_users), the Zenoh path, services and clocks (network), file
permissions (permissions), and the report they add up to (findings). The command itself is
armhand.client.cli.doctor_command."""
