"""Type stubs of the extension module ``spacetime._spacetime`` (the bindings under the
public API of ``spacetime``; use that instead)."""

from typing import List, Optional, Tuple

import numpy as np
import numpy.typing as npt

__version__: str

class SpacetimeError(ValueError):
    """A spacetime operation failed; the message is the CLI's one line."""

_Csr = Tuple[npt.NDArray[np.float64], npt.NDArray[np.integer], npt.NDArray[np.integer]]
_Arrays = Tuple[npt.NDArray[np.float64], npt.NDArray[np.int64], npt.NDArray[np.float64]]

class _Sequence:
    def __init__(
        self,
        frames: npt.NDArray[np.float64],
        faces: npt.NDArray[np.int64],
        times: Optional[npt.NDArray[np.float64]] = None,
    ) -> None: ...
    def times(self) -> npt.NDArray[np.float64]: ...
    def info_json(self) -> str: ...
    def file_names(self) -> Optional[List[str]]: ...

class _Operator:
    def __init__(
        self,
        seq: _Sequence,
        alpha: Optional[float] = None,
        alpha_relative: Optional[float] = None,
        weights: str = "dec",
        beta: Optional[float] = None,
    ) -> None: ...
    @property
    def alpha(self) -> float: ...
    @property
    def dims(self) -> Tuple[int, int]: ...
    def stiffness(self) -> _Csr: ...
    def mass(self) -> _Csr: ...
    def laplacian(self) -> _Csr: ...
    def laplacian_zero_row_sum(self) -> _Csr: ...
    def block(self, k: int, l: int) -> _Csr: ...
    def eigs(
        self, count: int, solver: str = "auto", progress: bool = False
    ) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], Optional[int]]: ...
    def update(self, seq: Optional[_Sequence] = None, alpha: Optional[float] = None) -> None: ...

def read_sequence(
    path: str, times: Optional[List[float]] = None, fps: Optional[float] = None, triangulate: bool = False
) -> Tuple[_Sequence, _Arrays]: ...
def edit(
    seq: _Sequence, text: Optional[str] = None, path: Optional[str] = None, progress: bool = False
) -> Tuple[npt.NDArray[np.float64], str]: ...

class _Editor:
    def __init__(self, seq: _Sequence, text: Optional[str] = None, path: Optional[str] = None) -> None: ...
    @property
    def handles(self) -> List[int]: ...
    def solve(self, targets: List[List[float]]) -> Tuple[npt.NDArray[np.float64], str]: ...
def smooth(
    seq: _Sequence,
    alpha: Optional[float] = None,
    alpha_relative: Optional[float] = None,
    strength: float = 1.0,
    steps: int = 1,
    fixed_frames: List[int] = ...,
    fixed_vertices: List[int] = ...,
    preserve_volume: bool = False,
    weights: str = "dec",
    beta: Optional[float] = None,
    solver: str = "auto",
) -> Tuple[npt.NDArray[np.float64], str]: ...
def noise(seq: _Sequence, sigma: float, seed: int = 1) -> npt.NDArray[np.float64]: ...
def write_sequence(
    seq: _Sequence, dir: str, format: str = "obj", names: Optional[List[str]] = None, force: bool = False
) -> List[str]: ...
def export_gltf(seq: _Sequence, path: str) -> None: ...
def render(
    seq: _Sequence, path: str, compare: Optional[_Sequence] = None, columns: int = 8, size: int = 200
) -> None: ...
def view(seq: _Sequence, path: str, compare: Optional[_Sequence] = None, color: str = "displacement") -> None: ...
