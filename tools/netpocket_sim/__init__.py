"""netpocket_sim: fmpy orchestration of the NetPocket capture studies.

Modules: :mod:`.interface` (an FMU's declared variables), :mod:`.wiring` (system.md's
connections), :mod:`.component` (one FMU2Slave instance), :mod:`.master` (the fixed-step
co-simulation master), :mod:`.scenarios` (scenario files), :mod:`.metrics` (system.md's
metrics), :mod:`.report` (metrics of a run, Markdown table), :mod:`.plots` (figures),
:mod:`.ssp` (SSP 1.0 file of the system), :mod:`.sweep` (parameter sweeps, local or Dask),
:mod:`.cli` (``python -m netpocket_sim``).
"""

from .master import MasterOptions, SimulationError, SimulationResult, simulate

__all__ = ["MasterOptions", "SimulationError", "SimulationResult", "simulate"]
