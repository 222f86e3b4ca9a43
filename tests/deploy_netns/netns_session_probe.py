"""Try to open a Zenoh session from a host config, with some keys overridden:

    python netns_session_probe.py ZENOH_CONFIG ['{"transport/link/tls/connect_certificate": null, ...}']

Prints one JSON line: {"opened": true, "routers": N} or {"opened": false, "error": "..."}.
Exit status 0 when opened, 1 when not."""

from __future__ import annotations

import json
import sys

import zenoh


def main() -> int:
    config = zenoh.Config.from_file(sys.argv[1])
    for key, value in json.loads(sys.argv[2] if len(sys.argv) > 2 else "{}").items():
        config.insert_json5(key, json.dumps(value))
    try:
        session = zenoh.open(config)
    except zenoh.ZError as error:
        print(json.dumps({"opened": False, "error": str(error)}), flush=True)
        return 1
    with session:
        routers = list(session.info.routers_zid())
    print(json.dumps({"opened": True, "routers": len(routers)}), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
