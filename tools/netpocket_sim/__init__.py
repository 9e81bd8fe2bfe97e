"""netpocket_sim: fmpy orchestration of the NetPocket capture studies.

Modules: :mod:`.interface` (an FMU's declared variables), :mod:`.wiring` (docs/design/system.md §7's
connections), :mod:`.component` (one FMU2Slave instance), :mod:`.master` (the fixed-step
co-simulation master), :mod:`.scenarios` (scenario files), :mod:`.metrics` (docs/design/system.md §9's
metrics), :mod:`.report` (metrics of a run, Markdown table), :mod:`.plots` (figures),
:mod:`.ssp` (SSP 1.0 file of the system), :mod:`.sweep` (parameter sweeps, local or Dask),
:mod:`.cli` (``python -m netpocket_sim``).
"""

from .master import MasterOptions, SimulationError, SimulationResult, simulate

__all__ = ["MasterOptions", "SimulationError", "SimulationResult", "simulate"]
