"""Run by a role venv's own python (`python -I -B role_probe.py ...`), never by the workspace:
reports, as one JSON document on stdout, what that install holds and does.

    role_probe.py modules [SKIP...] every armhand module found in the venv, and the error of
                                    each one that does not import (modules under a SKIP prefix,
                                    an extra the role does not install, are listed, not imported)
    role_probe.py help CMD...       `armhand CMD --help` for each CMD ("serve arm", ...), in
                                    this process: its exit code and the first lines it printed
"""

from __future__ import annotations

import contextlib
import importlib
import importlib.metadata
import io
import json
import pkgutil
import sys
import traceback


def modules(skip: list[str]) -> dict:
    import armhand

    found, failed = [], {}
    for info in pkgutil.walk_packages(armhand.__path__, prefix="armhand."):
        found.append(info.name)
        if any(info.name.startswith(prefix + ".") for prefix in skip):
            continue
        try:
            importlib.import_module(info.name)
        except BaseException:  # every failure is a finding, SystemExit too
            failed[info.name] = traceback.format_exc(limit=3)[-1500:]
    distributions = sorted(d.metadata["Name"] for d in importlib.metadata.distributions()
                           if d.metadata["Name"].startswith("armhand-"))
    return {"modules": found, "failed": failed, "distributions": distributions, "path": list(armhand.__path__)}


def help_of(commands: list[str]) -> dict:
    from armhand.client.cli.main import main

    results = {}
    for command in commands:
        out, err = io.StringIO(), io.StringIO()
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                code = main([*command.split(), "--help"])
            except SystemExit as exit_:
                code = exit_.code if isinstance(exit_.code, int) else (0 if exit_.code is None else 1)
            except BaseException:
                code, err = 1, io.StringIO(traceback.format_exc(limit=4))
        results[command] = {"code": code, "stdout": out.getvalue()[:400], "stderr": err.getvalue()[-1500:]}
    return results


if __name__ == "__main__":
    what, rest = sys.argv[1], sys.argv[2:]
    print(json.dumps(modules(rest) if what == "modules" else help_of(rest)))
