"""Shared fixtures: the calib program, the golden files, and a runner that
returns what the command line printed (stdout, stderr, exit status)."""

import json
import os
import pathlib
import subprocess

import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]
GOLDEN = pathlib.Path(os.environ.get("CALIB_GOLDEN_DIR", REPO / "tests" / "golden" / "data"))


def _binary():
    path = os.environ.get("CALIB_BINARY")
    if not path or not os.access(path, os.X_OK):
        pytest.fail("CALIB_BINARY must name the built calib program (ctest sets it)")
    return path


class Cli:
    def __init__(self, binary):
        self.binary = binary

    def run(self, *args, expect=0):
        done = subprocess.run([self.binary, *map(str, args)], capture_output=True, text=True)
        assert expect is None or done.returncode == expect, (
            f"calib {' '.join(map(str, args))} exited {done.returncode}:\n{done.stderr}")
        return done

    def json(self, *args):
        return json.loads(self.run(*args).stdout)

    def error(self, *args, expect):
        """The message (without the 'calib: ' prefix) of a command that fails."""
        text = self.run(*args, expect=expect).stderr.strip()
        assert text.startswith("calib: "), text
        return text[len("calib: "):]


@pytest.fixture(scope="session")
def cli():
    return Cli(_binary())


@pytest.fixture(scope="session")
def golden():
    return GOLDEN


def as_keywords(message):
    """A command-line message as Python gives it: every flag of the fit
    settings' table (--de-popsize) named by its keyword (de_popsize), the
    only difference the table allows between the two."""
    import re

    import calib
    flags = {s["flag"]: s["keyword"] for s in calib._calib.fit_settings()}
    return re.sub(r"--[a-z][a-z-]*", lambda m: flags.get(m.group(0), m.group(0)), message)


def without_seconds(doc):
    """The artefact document without its wall times (the only members that
    differ between two runs of the same fit)."""
    if isinstance(doc, dict):
        return {k: without_seconds(v) for k, v in doc.items() if k != "seconds"}
    if isinstance(doc, list):
        return [without_seconds(v) for v in doc]
    return doc
