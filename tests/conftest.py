"""Shared fixtures of the fmpy-driven tests: the packed FMUs in dist/ and a capturing logger.

`tools/test` packs the FMUs before pytest runs; a test whose FMU is missing is skipped with the
reason (never silently passed)."""

from __future__ import annotations

import ctypes
import pathlib
import shutil
import tempfile

import pytest
from fmpy import calloc, extract, free, read_model_description
from fmpy.fmi2 import (
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)

# The stand-in FMUs' fixtures (tests/standins.py), shared by every test module.
from standins import stand_ins, standin_plant  # noqa: F401

ROOT = pathlib.Path(__file__).resolve().parents[1]
DIST = ROOT / "dist"
PLANT = DIST / "NetPocket.fmu"
CONTROLLER = DIST / "AttitudeController.fmu"


def _require(path: pathlib.Path) -> pathlib.Path:
    if not path.is_file():
        pytest.skip(f"{path} is missing: run cargo run --release -p netpocket-tools --bin pack (tools/test does) first")
    return path


@pytest.fixture(scope="session")
def plant_fmu() -> pathlib.Path:
    return _require(PLANT)


@pytest.fixture(scope="session")
def controller_fmu() -> pathlib.Path:
    return _require(CONTROLLER)


@pytest.fixture(scope="session")
def plant_dir(plant_fmu):
    """The plant FMU extracted once into a folder whose name holds a space (exercises the
    percent-encoded resource location fmpy passes)."""
    tmp = pathlib.Path(tempfile.mkdtemp(prefix="netpocket fmu "))
    extract(str(plant_fmu), str(tmp))
    yield tmp
    shutil.rmtree(tmp, ignore_errors=True)


@pytest.fixture(scope="session")
def controller_dir(controller_fmu):
    tmp = pathlib.Path(tempfile.mkdtemp(prefix="netpocket ctl "))
    extract(str(controller_fmu), str(tmp))
    yield tmp
    shutil.rmtree(tmp, ignore_errors=True)


def value_references(fmu_or_dir) -> dict[str, int]:
    """Variable name -> value reference, from the FMU's own modelDescription.xml."""
    md = read_model_description(str(fmu_or_dir))
    return {v.name: v.valueReference for v in md.modelVariables}


class LogCapture:
    """fmi2CallbackFunctions whose logger records every message.

    The componentEnvironment is a sentinel pointer, so a test can check that the FMU passes
    back the importer's environment (not its own instance pointer)."""

    SENTINEL = 0x5EED

    def __init__(self) -> None:
        self.records: list[dict] = []
        self.callbacks = fmi2CallbackFunctions()
        self._logger = fmi2CallbackLoggerTYPE(self._log)
        self._alloc = fmi2CallbackAllocateMemoryTYPE(calloc)
        self._free = fmi2CallbackFreeMemoryTYPE(free)
        self.callbacks.logger = self._logger
        self.callbacks.allocateMemory = self._alloc
        self.callbacks.freeMemory = self._free
        self.callbacks.componentEnvironment = ctypes.c_void_p(self.SENTINEL)

    def _log(self, env, instance_name, status, category, message) -> None:
        self.records.append(
            {
                "env": env,
                "instance": instance_name.decode() if instance_name else None,
                "status": status,
                "category": None if category is None else category.decode(),
                "message": message.decode() if message is not None else None,
            }
        )

    def messages(self) -> str:
        return "\n".join(r["message"] or "" for r in self.records)

    def clear(self) -> None:
        self.records.clear()


@pytest.fixture
def log_capture() -> LogCapture:
    return LogCapture()
