"""spacetime: the discrete 3D+t Laplace operator of temporally coherent mesh sequences.

A sequence is ``K`` frames of one triangle mesh whose ``V`` vertices move. Read as a
3-dimensional CW complex in 4D space with the metric ``Diag(alpha, 1, 1, 1)``, Discrete
Exterior Calculus gives one sparse, symmetric, block-tridiagonal operator
(Fernandez Abrevaya et al. 2016, Eq. 6 and 8) in which ``alpha`` trades motion against
shape. This package reaches it from numpy and scipy::

    import spacetime
    seq = spacetime.read_sequence("frames/")            # a directory of .obj/.ply/.off
    op = spacetime.operator(seq, alpha_relative=1.0)
    W, M = op.stiffness, op.mass                        # scipy.sparse.csr_matrix
    frames, report = spacetime.edit(seq, {"keyframe": 0, "handles": [...]})

Rows and columns are frame-major: vertex ``i`` of frame ``k`` is row ``k * V + i``.
Every computation releases the GIL. Every failure raises :class:`SpacetimeError` (a
``ValueError``) with the one-line message the ``spacetime`` command prints. The API,
with an example per function: docs/python.md.
"""

from __future__ import annotations

import json
import os
from typing import Any, Dict, List, Optional, Sequence as _Seq, Tuple, Union

import numpy as np

from . import _spacetime
from ._spacetime import SpacetimeError

__all__ = [
    "Sequence",
    "Operator",
    "SpacetimeError",
    "read_sequence",
    "write_sequence",
    "operator",
    "edit",
    "Editor",
    "smooth",
    "noise",
    "eigs",
    "export_gltf",
    "render",
    "view",
]
__version__ = _spacetime.__version__

PathLike = Union[str, "os.PathLike[str]"]


def _float_array(value: Any, name: str, ndim: int, last: Optional[int] = None) -> np.ndarray:
    """``value`` as a C-contiguous float64 array (no copy when it already is one)."""
    try:
        a = np.asarray(value)
    except Exception as e:  # ragged lists and the like
        raise SpacetimeError(f"{name}: cannot be read as an array ({e})") from None
    if a.dtype.kind not in "fiu":
        raise SpacetimeError(f"{name} must hold numbers, got dtype {a.dtype}")
    if a.ndim != ndim or (last is not None and a.shape[-1] != last):
        want = {1: "(K,)", 3: "(K, V, 3)"}[ndim]
        raise SpacetimeError(f"{name} must have shape {want}, got {a.shape}")
    return np.ascontiguousarray(a, dtype=np.float64)


def _faces_array(value: Any) -> np.ndarray:
    """``value`` as a C-contiguous int64 ``(F, 3)`` array (no copy when it already is one)."""
    a = np.asarray(value)
    if a.size and a.dtype.kind not in "iu":
        raise SpacetimeError(f"faces must hold integer vertex ids, got dtype {a.dtype}")
    if a.ndim != 2 or a.shape[1] != 3:
        raise SpacetimeError(f"faces must have shape (F, 3), got {a.shape}")
    if a.dtype.kind == "u" and a.size and a.max() > np.iinfo(np.int64).max:
        raise SpacetimeError("faces: a vertex id is beyond int64")
    return np.ascontiguousarray(a, dtype=np.int64)


def _read_only(a: np.ndarray) -> np.ndarray:
    """A read-only view of ``a`` (sharing its memory)."""
    v = a.view()
    v.flags.writeable = False
    return v


class Sequence:
    """``K`` frames of one triangle mesh: positions, faces and frame times, validated.

    ``Sequence(frames, faces, times=None)``: ``frames`` is ``(K, V, 3)`` and ``faces``
    ``(F, 3)`` (0-based vertex ids), any array-like; ``times`` is ``(K,)``, strictly
    increasing (default ``0, 1, ..., K-1``). The faces must form a 2-manifold and every
    coordinate must be finite, ``|x| <= 1e100``, the largest at least ``1e-100``.

    Conversion: ``frames`` and ``times`` are converted once to C-contiguous float64 and
    ``faces`` to int64; an argument that already is one is not copied (``.frames`` is a
    read-only view of it). The Rust side keeps its own copy of the positions (``K V 3``
    doubles) for the computations, so change positions by making a new ``Sequence``.

    >>> import numpy as np, spacetime
    >>> tri = np.array([[[0, 0, 0], [1, 0, 0], [0, 1, 0]]] * 2, dtype=float)
    >>> s = spacetime.Sequence(tri, [[0, 1, 2]])
    >>> s.n_frames, s.n_vertices, s.info()["boundary_edges"]
    (2, 3, 3)
    """

    __slots__ = ("_frames", "_faces", "_times", "_inner")

    def __init__(self, frames: Any, faces: Any, times: Any = None) -> None:
        f = _float_array(frames, "frames", 3, 3)
        tri = _faces_array(faces)
        t = None if times is None else _float_array(times, "times", 1)
        if t is not None and t.shape[0] != f.shape[0]:
            raise SpacetimeError(f"{t.shape[0]} frame times given for {f.shape[0]} frames")
        inner = _spacetime._Sequence(f, tri, t)
        self._set(inner, f, tri, inner.times() if t is None else t)

    def _set(self, inner: Any, frames: np.ndarray, faces: np.ndarray, times: np.ndarray) -> None:
        self._inner = inner
        self._frames = _read_only(frames)
        self._faces = _read_only(faces)
        self._times = _read_only(times)

    @classmethod
    def _wrap(cls, inner: Any, frames: np.ndarray, faces: np.ndarray, times: np.ndarray) -> "Sequence":
        s = cls.__new__(cls)
        s._set(inner, frames, faces, times)
        return s

    @property
    def frames(self) -> np.ndarray:
        """Positions, ``(K, V, 3)`` float64, read-only."""
        return self._frames

    @property
    def faces(self) -> np.ndarray:
        """Triangles, ``(F, 3)`` int64 vertex ids, read-only."""
        return self._faces

    @property
    def times(self) -> np.ndarray:
        """Frame times ``t^0 < ... < t^{K-1}``, ``(K,)`` float64, read-only."""
        return self._times

    @property
    def n_frames(self) -> int:
        """``K``."""
        return int(self._frames.shape[0])

    @property
    def n_vertices(self) -> int:
        """``V``, vertices per frame."""
        return int(self._frames.shape[1])

    @property
    def file_names(self) -> Optional[List[str]]:
        """The frame files' names when read from files, else ``None``."""
        return self._inner.file_names()

    def info(self) -> Dict[str, Any]:
        """What ``spacetime info --json`` prints: counts, topology (manifold, closed,
        boundary loops, components, Euler characteristic, genus, orientation), the 3D+t
        complex's cells, bounding box, edge lengths and per-slab motion. ``path``,
        ``format`` and ``frame_files`` are ``None`` / empty for a sequence made in memory.
        """
        return json.loads(self._inner.info_json())

    def __repr__(self) -> str:
        return f"spacetime.Sequence({self.n_frames} frames of {self.n_vertices} vertices, {self._faces.shape[0]} faces)"


def _whole(value: Any, name: str) -> int:
    """``value`` as a whole number from 0 to ``2^64 - 1`` (what the Rust side takes): a
    ``TypeError`` naming ``name`` where it is not an integer (a float is not silently
    truncated, nor a bool read as 0 or 1), a :class:`SpacetimeError` where it is out of
    that range."""
    import operator

    try:
        if isinstance(value, (bool, np.bool_)):
            raise TypeError
        v = operator.index(value)
    except TypeError:
        raise TypeError(f"{name} must be an integer, got {type(value).__name__}") from None
    if not 0 <= v < 2**64:
        raise SpacetimeError(f"{name} must be a whole number from 0 to 2^64 - 1, got {v}")
    return v


def _real(value: Any, name: str) -> float:
    """``value`` as a float: a ``TypeError`` naming ``name`` where it is not a number
    (``"1"`` or ``True`` is no alpha; ``float()`` alone would take both)."""
    if not isinstance(value, (str, bytes, bool, np.bool_)):
        try:
            return float(value)
        except (TypeError, ValueError):
            pass
    raise TypeError(f"{name} must be a number, got {type(value).__name__}")


def _optional_real(value: Any, name: str) -> Optional[float]:
    """``None``, or :func:`_real` of ``value``."""
    return None if value is None else _real(value, name)


def _flag(value: Any, name: str) -> bool:
    """``value``, a ``bool``: a ``TypeError`` naming ``name`` for anything else (``bool()``
    would read ``force="no"`` as ``True``)."""
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    raise TypeError(f"{name} must be True or False, got {type(value).__name__}")


def _file_name(value: Any, name: str) -> str:
    """``value``, a file name as ``str`` (or a path-like of one): a ``TypeError`` naming
    ``name`` for anything else (``str()`` would make ``b"0.obj"`` the name ``b'0.obj'``)."""
    if isinstance(value, (str, os.PathLike)):
        v = os.fspath(value)
        if isinstance(v, str):
            return v
    raise TypeError(f"{name} must be a file name (str), got {type(value).__name__}")


def _path(value: Any, name: str) -> str:
    """``value``, a path as ``str`` (or a path-like of one): a ``TypeError`` naming
    ``name`` for anything else (a ``bytes`` path reached Rust as "'bytes' object is not
    an instance of 'str'"), a :class:`SpacetimeError` for an empty one (it was named
    ``""``, as ": no such file or directory")."""
    v = os.fspath(value) if isinstance(value, (str, os.PathLike)) else None
    if not isinstance(v, str):
        raise TypeError(f"{name} must be a path (str or os.PathLike), got {type(value).__name__}")
    if not v:
        raise SpacetimeError(f"{name}: the path is empty")
    return v


def _inner(value: Any, cls: type, name: str) -> Any:
    """The Rust object behind ``value``, a ``cls``; a ``TypeError`` naming ``name`` else."""
    if not isinstance(value, cls):
        raise TypeError(f"{name} must be a spacetime.{cls.__name__}, got {type(value).__name__}")
    return value._inner


def _edit_source(edit: Any) -> Tuple[Optional[str], Optional[str]]:
    """``(text, path)`` of an edit given as a dict (its JSON text) or as a path, the other
    ``None``; a :class:`SpacetimeError` for anything else or a dict JSON cannot hold."""
    def numpy_value(value: Any) -> Any:
        # Arrays and numpy scalars (a handle's vertices as np.int64, a translate as an
        # array) as the lists and numbers JSON holds.
        if isinstance(value, (np.ndarray, np.generic)):
            return value.tolist()
        raise TypeError(f"Object of type {type(value).__name__} is not JSON serializable")

    if isinstance(edit, dict):
        try:
            return json.dumps(edit, allow_nan=False, default=numpy_value), None
        except (TypeError, ValueError) as e:
            raise SpacetimeError(f"edit: not an edit file's JSON ({e})") from None
    if isinstance(edit, (str, os.PathLike)):
        path = _path(edit, "edit")
        # JSON text given for a path read as "cannot read {...}: no such file".
        if path.lstrip().startswith("{") and not os.path.exists(path):
            raise SpacetimeError(
                "edit: a str is the path of an edit file, and this one is JSON text: give it as a dict "
                "(json.loads(text)) or write it to a file"
            )
        return None, path
    raise SpacetimeError(f"edit must be a dict or a path, got {type(edit).__name__}")


def read_sequence(
    path: PathLike,
    *,
    times: Optional[_Seq[float]] = None,
    fps: Optional[float] = None,
    triangulate: bool = False,
) -> Sequence:
    """Reads a sequence exactly as the CLI does: a directory of ``.obj``, ``.ply`` or
    ``.off`` frames in natural order (``1.obj, 2.obj, ..., 10.obj``), or one file.

    ``times`` gives one time per frame (strictly increasing), ``fps`` the frame rate
    (``t^k = k / fps``); by default ``t^k = k``. ``triangulate`` fan-triangulates
    polygons instead of refusing them. Every frame must have frame 0's vertex count and
    face list. The arrays returned own Rust's buffers (no copy). Frames are timed by
    position: where the numbers of a directory's files jump (``1.obj, 2.obj, 4.obj``: a
    file missing?) without ``times``, a ``UserWarning`` names the jump.

    >>> seq = spacetime.read_sequence("frames/", fps=24)  # doctest: +SKIP
    """
    if times is not None and fps is not None:
        raise SpacetimeError("give times or fps, not both")
    t = None if times is None else [_real(x, f"times[{i}]") for i, x in enumerate(times)]
    f = _optional_real(fps, "fps")
    inner, (frames, faces, ts) = _spacetime.read_sequence(_path(path, "path"), t, f, _flag(triangulate, "triangulate"))
    return Sequence._wrap(inner, frames, faces, ts)


def write_sequence(
    seq: Sequence,
    dir: PathLike,
    format: str = "obj",
    *,
    names: Optional[_Seq[str]] = None,
    force: bool = False,
) -> List[str]:
    """Writes every frame of ``seq`` into ``dir`` (created if needed), all or nothing.

    ``format`` is ``"obj"``, ``"ply"`` (binary) or ``"off"``; OBJ and OFF keep every bit
    (shortest round-trip digits). ``names`` default to the files ``seq`` was read from
    (with ``format``'s extension), else ``0000.obj, 0001.obj, ...``; ``names`` given end
    in ``format``'s extension (a frame is read back by it) and sort in frame order (a
    directory is read in natural order: ``2.obj`` before ``10.obj``). Refused: a target
    that is one of ``seq``'s own files or its directory, a target that is not a regular
    file, two frames under one name (or under names of one frame, ``1.obj`` and
    ``01.obj``, or names differing only in case), and a directory that already holds
    other frame files (unless ``force``). Returns the paths written.

    >>> spacetime.write_sequence(seq, "out/", "ply")  # doctest: +SKIP
    """
    written = _spacetime.write_sequence(
        _inner(seq, Sequence, "seq"),
        _path(dir, "dir"),
        format,
        None if names is None else [_file_name(n, f"names[{i}]") for i, n in enumerate(names)],
        _flag(force, "force"),
    )
    return [os.fspath(p) for p in written]


def _csr(parts: Tuple[np.ndarray, np.ndarray, np.ndarray], shape: Tuple[int, int]) -> Any:
    import scipy.sparse

    data, indices, indptr = parts
    return scipy.sparse.csr_matrix((data, indices, indptr), shape=shape, copy=False)


class Operator:
    """The 3D+t operator of a sequence: stiffness, mass and Laplacians as
    ``scipy.sparse.csr_matrix``, frame-major (row ``k * V + i``), exactly the matrices
    ``spacetime operator --matrix ...`` writes. Made by :func:`operator`.

    - ``stiffness``: ``W = d0^T *1 d0`` (weak Laplacian; symmetric, positive
      semidefinite, rows summing to 0; ``w_ij = |*e| / |e|``, paper Eq. 20);
    - ``mass``: ``M = *0 = diag(|*v|)``, the barycentric dual volumes;
    - ``laplacian``: ``Delta = M^-1/2 W M^-1/2`` (paper Eq. 6);
    - ``laplacian_zero_row_sum``: ``Delta``'s off-diagonal entries with the diagonal
      making rows sum to zero (paper Eq. 7, 11; it equals ``Delta``'s diagonal only
      where neighbouring dual volumes are equal).

    Each matrix is built on first access and kept until :meth:`update`; its arrays are
    Rust's buffers handed to scipy (int32 indices where they fit), one copy of the
    operator's values in all.
    """

    __slots__ = ("_inner", "_cache", "_shape")

    def __init__(self, inner: Any) -> None:
        self._inner = inner
        k, v = inner.dims
        self._shape = (k * v, k * v)
        self._cache: Dict[str, Any] = {}

    def _get(self, name: str) -> Any:
        if name not in self._cache:
            self._cache[name] = _csr(getattr(self._inner, name)(), self._shape)
        return self._cache[name]

    @property
    def stiffness(self) -> Any:
        """``W = d0^T *1 d0``, ``(KV, KV)`` CSR."""
        return self._get("stiffness")

    @property
    def mass(self) -> Any:
        """``M = *0``, diagonal, ``(KV, KV)`` CSR."""
        return self._get("mass")

    @property
    def laplacian(self) -> Any:
        """``Delta = M^-1/2 W M^-1/2`` (paper Eq. 6), ``(KV, KV)`` CSR."""
        return self._get("laplacian")

    @property
    def laplacian_zero_row_sum(self) -> Any:
        """The zero-row-sum Laplacian (paper Eq. 7, 11), ``(KV, KV)`` CSR."""
        return self._get("laplacian_zero_row_sum")

    @property
    def alpha(self) -> float:
        """The absolute ``alpha`` of the metric ``Diag(alpha, 1, 1, 1)``."""
        return float(self._inner.alpha)

    def block(self, k: int, l: int) -> Any:
        """Block ``(k, l)`` of the stiffness, ``(V, V)`` CSR: frame ``k``'s rows, frame
        ``l``'s columns (paper Eq. 8; zero unless ``|k - l| <= 1`` for the DEC weights)."""
        _, v = self._inner.dims
        return _csr(self._inner.block(_whole(k, "k"), _whole(l, "l")), (v, v))

    def update(self, seq: Optional[Sequence] = None, alpha: Optional[float] = None) -> "Operator":
        """Recomputes every value in place for new positions (``seq``: same faces and
        frame count) and/or a new absolute ``alpha``; the pattern is reused. Returns
        ``self``."""
        inner = None if seq is None else _inner(seq, Sequence, "seq")
        self._inner.update(inner, _optional_real(alpha, "alpha"))
        self._cache.clear()
        return self

    def __repr__(self) -> str:
        k, v = self._inner.dims
        return f"spacetime.Operator({k} frames of {v} vertices, alpha {self.alpha:g})"


def operator(
    seq: Sequence,
    *,
    alpha: Optional[float] = None,
    alpha_relative: Optional[float] = None,
    weights: str = "dec",
    beta: Optional[float] = None,
) -> Operator:
    """The 3D+t operator of ``seq`` under the metric ``Diag(alpha, 1, 1, 1)``.

    Give exactly one of ``alpha`` (absolute) and ``alpha_relative`` ``a``:
    ``alpha = a (mean spatial edge length / mean time step)^2``, so that at ``a = 1`` a
    still vertex's temporal edge is as long as an average spatial edge. ``weights`` is
    ``"dec"`` (the operator), or for comparison ``"uniform"`` or ``"gaussian-temporal"``
    (width ``beta`` frames, default 1), which define a stiffness only.

    >>> op = spacetime.operator(seq, alpha_relative=1.0)  # doctest: +SKIP
    >>> W = op.stiffness                                 # doctest: +SKIP
    """
    if (alpha is None) == (alpha_relative is None):
        raise SpacetimeError("give exactly one of alpha and alpha_relative")
    inner = _spacetime._Operator(
        _inner(seq, Sequence, "seq"),
        _optional_real(alpha, "alpha"),
        _optional_real(alpha_relative, "alpha_relative"),
        str(weights),
        _optional_real(beta, "beta"),
    )
    return Operator(inner)


def eigs(
    op: Operator, k: int, *, solver: str = "auto", progress: bool = False
) -> Tuple[np.ndarray, np.ndarray]:
    """The lowest ``k`` eigenpairs of ``W phi = lambda M phi`` (``op.stiffness``,
    ``op.mass``). ``solver`` is ``"shift-invert"`` (Lanczos with thick restarts on one
    sparse Cholesky factor, fully reorthogonalised in the ``M``-inner product, the faster
    where that factor fits), ``"lobpcg"`` (preconditioned by the frames' block
    Gauss-Seidel sweep, memory linear in ``K V``) or ``"auto"``, the first where its
    factor fits in the memory available, else the second, as ``spacetime spectrum
    --eigensolver``. The constant vector (eigenvalue 0) is found exactly. Returns the
    values ``(k,)`` ascending and the ``M``-orthonormal vectors ``(K V, k)``, frame-major
    rows (docs/spectrum.md). Raises :class:`SpacetimeError` where more of them than the
    pencil has null vectors lie below its rounding (``1024 eps`` times its largest
    ``W_ii / M_ii``: an alpha far from the natural one), since they would be that
    rounding, not eigenvalues. ``progress`` prints where the solver stands to standard
    error every half second; Ctrl-C stops it at its next block of solves or step.

    >>> values, vectors = spacetime.eigs(spacetime.operator(seq, alpha_relative=1.0), 20)  # doctest: +SKIP
    """
    if not isinstance(solver, str):
        raise TypeError(f"solver must be 'auto', 'shift-invert' or 'lobpcg', got {type(solver).__name__}")
    inner = _inner(op, Operator, "op")
    values, vectors, _ = inner.eigs(_whole(k, "k"), solver, _flag(progress, "progress"))
    return values, vectors


def edit(
    seq: Sequence, edit: Union[Dict[str, Any], PathLike], *, progress: bool = False
) -> Tuple[np.ndarray, Dict[str, Any]]:
    """Spacetime ARAP editing, exactly as ``spacetime edit`` runs it.

    ``edit`` is a dict with the edit file's schema (docs/editing.md: ``keyframe``,
    ``handles``, ``roi``, ``alpha`` or ``alpha_relative``, ``tolerance``, ...) or the
    path of such a JSON file (numpy arrays and scalars stand for its lists and numbers:
    ``"vertices": np.flatnonzero(mask)``). Step 1 edits the key frame (static ARAP), step 2
    propagates it through time by 4D ARAP on the operator's stiffness. Returns the
    edited frames, ``(K, V, 3)`` float64 (owning Rust's buffer), and the report that
    ``--report`` writes (iterations, ``converged``, ``stop_reason``, energy per
    iteration, timings, ...). ``progress`` prints the iteration to standard error.

    >>> frames, report = spacetime.edit(seq, {"keyframe": 0, "handles": [
    ...     {"select": {"vertices": [0]}, "translate": [0.1, 0, 0]}]})  # doctest: +SKIP
    """
    text, path = _edit_source(edit)
    frames, report = _spacetime.edit(_inner(seq, Sequence, "seq"), text, path, _flag(progress, "progress"))
    return frames, json.loads(report)


class Editor:
    """A prepared spacetime ARAP edit, for interactive use (libigl's
    ``arap_precomputation`` / ``arap_solve`` split, in 4D): the constructor does once
    what does not depend on where the handles go (the window's operator, the
    constraint split, the factorisations); ``solve(targets)`` re-solves for new handle
    positions, warm-started from the previous solves (their results extrapolated along
    the handles' last move, and the accelerator's window of differences kept).

    ``edit`` is a dict or a path, as for :func:`edit`; its handle targets are the
    default of nothing: ``solve`` gives them.

    >>> ed = spacetime.Editor(seq, {"keyframe": 4, "handles": [
    ...     {"select": {"vertices": [0]}, "translate": [0.1, 0, 0]}]})  # doctest: +SKIP
    >>> frames, report = ed.solve(seq.frames[4][ed.handles] + [0.05, 0, 0])  # doctest: +SKIP
    """

    def __init__(self, seq: Sequence, edit: Union[Dict[str, Any], PathLike]):
        text, path = _edit_source(edit)
        self._inner = _spacetime._Editor(_inner(seq, Sequence, "seq"), text, path)

    @property
    def handles(self) -> np.ndarray:
        """The handle vertex ids, ascending: the rows ``solve`` takes targets for."""
        return np.asarray(self._inner.handles, dtype=np.int64)

    def solve(self, targets: Any) -> Tuple[np.ndarray, Dict[str, Any]]:
        """The edit with the handles at ``targets`` (``(H, 3)``, one key-frame position
        per handle vertex, in ``handles`` order): the frames ``(K, V, 3)`` and the
        report, as :func:`edit` returns them."""
        t = np.asarray(targets)
        if t.dtype.kind not in "fiu":
            raise SpacetimeError(f"targets must hold numbers, got dtype {t.dtype}")
        t = t.astype(np.float64)
        h = len(self._inner.handles)
        if t.shape != (h, 3):
            raise SpacetimeError(f"targets must have shape ({h}, 3), got {t.shape}")
        frames, report = self._inner.solve(t.tolist())
        return frames, json.loads(report)


def smooth(
    seq: Sequence,
    *,
    alpha: Optional[float] = None,
    alpha_relative: Optional[float] = None,
    strength: float,
    steps: int = 1,
    fixed_frames: _Seq[int] = (),
    fixed_vertices: _Seq[int] = (),
    preserve_volume: bool = False,
    weights: str = "dec",
    beta: Optional[float] = None,
    solver: str = "auto",
) -> Tuple[np.ndarray, Dict[str, Any]]:
    """Implicit spacetime smoothing, exactly as ``spacetime smooth`` runs it.

    Each of ``steps`` steps solves ``(M + h W) X' = M X`` on the whole sequence (Desbrun
    et al. 1999's implicit step on the 3D+t operator), ``W`` and ``M`` the stiffness and
    mass of the current positions and ``h = strength * mean_edge_length^2``, so that
    noise is smoothed in space and jitter in time together, ``alpha`` trading one
    against the other (exactly one of ``alpha`` and ``alpha_relative``).
    ``fixed_frames`` and ``fixed_vertices`` keep their input positions;
    ``preserve_volume`` rescales each frame of a closed mesh to its input volume;
    ``weights`` as in :func:`operator`; ``solver`` ``"auto"``, ``"pcg"`` or
    ``"direct"``. Returns the smoothed frames ``(K, V, 3)`` and the report (alpha, h,
    solver, iterations, timings).

    >>> frames, report = spacetime.smooth(seq, alpha_relative=1.0, strength=0.5)  # doctest: +SKIP
    """
    if (alpha is None) == (alpha_relative is None):
        raise SpacetimeError("give exactly one of alpha and alpha_relative")
    frames, report = _spacetime.smooth(
        _inner(seq, Sequence, "seq"),
        _optional_real(alpha, "alpha"),
        _optional_real(alpha_relative, "alpha_relative"),
        _real(strength, "strength"),
        _whole(steps, "steps"),
        [_whole(f, f"fixed_frames[{i}]") for i, f in enumerate(fixed_frames)],
        [_whole(v, f"fixed_vertices[{i}]") for i, v in enumerate(fixed_vertices)],
        _flag(preserve_volume, "preserve_volume"),
        str(weights),
        _optional_real(beta, "beta"),
        str(solver),
    )
    return frames, json.loads(report)


def noise(seq: Sequence, sigma: float, *, seed: int = 1) -> Sequence:
    """``seq`` with i.i.d. Gaussian noise of standard deviation ``sigma`` times the
    bounding-box diagonal on every coordinate, from a ChaCha8 stream seeded by ``seed``
    (the same noise as ``spacetime noise`` on every machine)."""
    frames = _spacetime.noise(_inner(seq, Sequence, "seq"), _real(sigma, "sigma"), _whole(seed, "seed"))
    return Sequence(frames, seq.faces, seq.times)


def export_gltf(seq: Sequence, path: PathLike) -> None:
    """Writes ``seq`` as glTF 2.0 binary (``.glb``): the mesh, one morph target per
    frame, an animation stepping through them at the frame times (values as float32;
    values beyond float32 are refused). ``path`` ends in ``.glb``."""
    _spacetime.export_gltf(_inner(seq, Sequence, "seq"), _path(path, "path"))


def render(
    seq: Sequence, path: PathLike, compare: Optional[Sequence] = None, *, columns: int = 8, size: int = 200
) -> None:
    """Writes a filmstrip PNG of ``columns`` evenly spaced frames (``size`` pixels per
    cell), one camera for every frame; ``compare`` (same faces and frame count) is drawn
    below, coloured by its displacement from ``seq``, with a legend. ``path`` ends in
    ``.png``."""
    _spacetime.render(
        _inner(seq, Sequence, "seq"),
        _path(path, "path"),
        None if compare is None else _inner(compare, Sequence, "compare"),
        _whole(columns, "columns"),
        _whole(size, "size"),
    )


def view(seq: Sequence, path: PathLike, compare: Optional[Sequence] = None, *, color: str = "displacement") -> None:
    """Writes the browser viewer of ``spacetime view``: one self-contained HTML page that
    plays ``seq`` at its frame times (WebGL2, offline). ``compare`` (same faces and frame
    count) is shown beside it, coloured by its displacement from ``seq``, with a legend
    and a per-frame plot; ``color="none"`` draws plain grey. ``#frame=N&paused=1`` after
    the file name opens it at frame ``N``, paused. ``path`` ends in ``.html`` or
    ``.htm``."""
    other = None if compare is None else _inner(compare, Sequence, "compare")
    _spacetime.view(_inner(seq, Sequence, "seq"), _path(path, "path"), other, str(color))
