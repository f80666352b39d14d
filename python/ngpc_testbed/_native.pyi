"""The extension module (Rust, pyo3): what ``ngpc_testbed`` wraps. Use ``ngpc_testbed``'s own
functions; these are its raw calls."""

from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np
import numpy.typing as npt

__version__: str

class ScenarioError(ValueError):
    """A scenario, a flag-like argument or a setting that is not allowed: the command line's
    located message (file, line, key, what is allowed)."""

class RunError(RuntimeError):
    """A run that failed (diverged, non-finite, left its joint limits) or an output that could
    not be written."""

class NativeInterrupt(Exception):
    """Ctrl-C: ``args`` = (message, what finished)."""

class Scenario:
    @staticmethod
    def from_file(path: str) -> "Scenario": ...
    @staticmethod
    def from_toml(text: str, base_dir: str) -> "Scenario": ...
    @staticmethod
    def from_json(text: str, base_dir: str) -> "Scenario": ...
    @staticmethod
    def from_parts(text: str, path: str, file: bool) -> "Scenario": ...
    def parts(self) -> Tuple[str, str, bool]: ...
    @property
    def name(self) -> str: ...
    @property
    def plants(self) -> List[str]: ...
    @property
    def controllers(self) -> List[str]: ...

RawRun = Tuple[str, str, str, Dict[str, npt.NDArray[np.float64]], Dict[str, str]]

def run(
    scenario: Scenario,
    plants: Sequence[str],
    controllers: Sequence[str],
    duration: Optional[float],
    set: Sequence[Tuple[str, str]],
    save: Optional[str],
    threads: int,
) -> List[RawRun]: ...
def sweep(
    scenario: Scenario,
    set: Sequence[Tuple[str, str]],
    monte_carlo: int,
    plants: Sequence[str],
    threads: int,
    shard: Optional[Tuple[int, int]] = None,
) -> Tuple[Dict[str, object], Optional[str]]: ...
def merge(texts: Sequence[str]) -> Dict[str, object]: ...
def gains(rho: int, order: int, horizon: float) -> str: ...
def model(scenario: Scenario, at: Sequence[Tuple[str, float]]) -> str: ...
def analyze(
    scenario: Scenario,
    controllers: Sequence[str],
    plants: Sequence[str],
    linear_only: bool,
    frequencies: Optional[str],
    threads: int,
) -> str: ...
def check(scenarios: Sequence[str], baseline: str, bless: bool) -> str: ...
