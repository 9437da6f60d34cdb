"""The operator from Python against independent computations: the CLI's Matrix Market
and .npz files (bit for bit, read by scipy), the spec's static identity computed here in numpy, and libigl."""

import numpy as np
import pytest
import scipy.io
import scipy.sparse

import spacetime


def canonical(m):
    m = scipy.sparse.csr_matrix(m)
    m.sum_duplicates()
    m.sort_indices()
    return m


def assert_bit_equal(a, b):
    a, b = canonical(a), canonical(b)
    assert a.shape == b.shape
    assert np.array_equal(a.indptr, b.indptr) and np.array_equal(a.indices, b.indices)
    assert np.array_equal(a.data.view(np.uint64), b.data.view(np.uint64)), "values differ in some bit"


@pytest.mark.parametrize(
    "options",
    [
        ["--alpha", "0.7", "--matrix", "stiffness"],
        ["--alpha", "0.7", "--matrix", "mass"],
        ["--alpha-relative", "2", "--matrix", "laplacian"],
        ["--alpha-relative", "2", "--matrix", "laplacian-zero-row-sum"],
        ["--alpha", "3", "--matrix", "stiffness", "--weights", "uniform"],
        ["--alpha", "3", "--matrix", "stiffness", "--weights", "gaussian-temporal", "--beta", "1.5"],
    ],
)
@pytest.mark.parametrize("extension", ["mtx", "npz"])
def test_matrices_equal_the_cli_bit_for_bit(tmp_path, cli, fixture_dir, options, extension):
    seq_dir = fixture_dir("twisting-cylinder", 5)
    out = tmp_path / f"m.{extension}"
    cli("operator", seq_dir, *options, "--out", out, "--fps", "24")
    if extension == "npz":
        # scipy's own reader of save_npz files; the stored pattern as the CLI wrote it.
        expected = scipy.sparse.load_npz(str(out))
        assert expected.format == "csr" and expected.indices.dtype == np.int32
        assert expected.has_sorted_indices
    else:
        expected = scipy.io.mmread(str(out))
    seq = spacetime.read_sequence(seq_dir, fps=24)
    kw = dict(zip(options[0::2], options[1::2]))
    op = spacetime.operator(
        seq,
        alpha=float(kw["--alpha"]) if "--alpha" in kw else None,
        alpha_relative=float(kw["--alpha-relative"]) if "--alpha-relative" in kw else None,
        weights=kw.get("--weights", "dec"),
        beta=float(kw["--beta"]) if "--beta" in kw else None,
    )
    got = getattr(op, kw["--matrix"].replace("-", "_"))
    assert isinstance(got, scipy.sparse.csr_matrix)
    assert_bit_equal(got, expected)


def barycentric_stiffness(x, faces):
    """W_s with w_ij = sum over faces f of ij of |c_f - m_ij| / |x_i - x_j|, and the
    barycentric areas A_i (docs/conventions.md, Property 2), in numpy."""
    n = len(x)
    w = {}
    area = np.zeros(n)
    for t in faces:
        p = x[t]
        c = p.mean(axis=0)
        area[t] += np.linalg.norm(np.cross(p[1] - p[0], p[2] - p[0])) / 6.0
        for a, b in ((0, 1), (1, 2), (2, 0)):
            i, j = sorted((t[a], t[b]))
            m = (x[i] + x[j]) / 2.0
            w[(i, j)] = w.get((i, j), 0.0) + np.linalg.norm(c - m) / np.linalg.norm(x[i] - x[j])
    rows, cols, vals = [], [], []
    for (i, j), v in w.items():
        rows += [i, j, i, j]
        cols += [j, i, i, j]
        vals += [-v, -v, v, v]
    return scipy.sparse.csr_matrix((vals, (rows, cols)), shape=(n, n)), area


def test_a_still_sequence_gives_the_static_identity(fixture_dir):
    # docs/conventions.md, Property 2: W = blockdiag(sqrt(alpha) h_k W_s) + T, T coupling (i,k)
    # and (i,k+1) with weight A_i / (sqrt(alpha) dt_k); *0 = sqrt(alpha) h_k A_i.
    base = spacetime.read_sequence(fixture_dir("wobbling-sphere", 2))
    x = np.array(base.frames[1])
    times = np.array([0.0, 0.5, 1.7, 2.0, 3.25])
    k, v = len(times), len(x)
    seq = spacetime.Sequence(np.repeat(x[None], k, axis=0), base.faces, times)
    alpha = 0.37
    op = spacetime.operator(seq, alpha=alpha)
    ws, area = barycentric_stiffness(x, np.asarray(base.faces))
    dt = np.diff(times)
    h = np.array([(dt[max(i - 1, 0)] if i > 0 else 0) + (dt[i] if i < k - 1 else 0) for i in range(k)]) / 2.0
    sa = np.sqrt(alpha)
    blocks = scipy.sparse.block_diag([sa * h[i] * ws for i in range(k)], format="csr")
    t_rows, t_cols, t_vals = [], [], []
    for s in range(k - 1):
        wt = area / (sa * dt[s])
        a, b = s * v + np.arange(v), (s + 1) * v + np.arange(v)
        t_rows += [a, b, a, b]
        t_cols += [b, a, a, b]
        t_vals += [-wt, -wt, wt, wt]
    t = scipy.sparse.csr_matrix((np.concatenate(t_vals), (np.concatenate(t_rows), np.concatenate(t_cols))), shape=(k * v, k * v))
    expected = (blocks + t).toarray()
    got = op.stiffness.toarray()
    assert np.abs(got - expected).max() <= 1e-12 * np.abs(expected).max()
    mass = np.concatenate([sa * h[i] * area for i in range(k)])
    assert np.allclose(op.mass.diagonal(), mass, rtol=1e-12, atol=0)


def test_libigl_takes_our_arrays_and_agrees_on_an_equilateral_lattice():
    # docs/conventions.md, Property 6: on an equilateral lattice the barycentric dual length is
    # the circumcentric one, so a still frame's spatial block is libigl's cotmatrix,
    # negated, times sqrt(alpha) h_k.
    igl = pytest.importorskip("igl")
    n = 6
    pts, faces = [], []
    for j in range(n):
        for i in range(n):
            pts.append([i + 0.5 * j, j * np.sqrt(3) / 2, 0.0])
    for j in range(n - 1):
        for i in range(n - 1):
            a, b, c, d = j * n + i, j * n + i + 1, (j + 1) * n + i, (j + 1) * n + i + 1
            faces += [[a, b, c], [b, d, c]]
    x = np.array(pts)
    seq = spacetime.Sequence(np.stack([x, x, x]), faces, [0.0, 1.0, 2.0])
    op = spacetime.operator(seq, alpha=2.0)
    cot = igl.cotmatrix(seq.frames[0], seq.faces)
    m = igl.massmatrix(seq.frames[1], seq.faces, igl.MASSMATRIX_TYPE_BARYCENTRIC)
    block = op.block(0, 0).toarray() / (np.sqrt(2.0) * 0.5)
    off = ~np.eye(len(x), dtype=bool)
    assert np.abs(block[off] + cot.toarray()[off]).max() <= 1e-12
    # The barycentric areas are libigl's barycentric mass: *0 = sqrt(alpha) h_k A_i.
    assert np.allclose(op.mass.diagonal()[: len(x)], np.sqrt(2.0) * 0.5 * m.diagonal(), rtol=1e-12, atol=0)


def test_block_update_and_alpha(fixture_dir):
    seq = spacetime.read_sequence(fixture_dir("bending-bar", 4))
    op = spacetime.operator(seq, alpha_relative=1.0)
    v = seq.n_vertices
    w = op.stiffness
    for k, l in [(0, 0), (1, 2), (3, 2), (0, 3)]:
        expected = w[k * v : (k + 1) * v, l * v : (l + 1) * v]
        assert (op.block(k, l) != expected).nnz == 0
    fresh = spacetime.operator(seq, alpha=5.0)
    op.update(alpha=5.0)
    assert op.alpha == 5.0
    assert_bit_equal(op.stiffness, fresh.stiffness)
    moved = spacetime.Sequence(np.asarray(seq.frames) * 2.0, seq.faces, seq.times)
    op.update(seq=moved, alpha=20.0)
    assert_bit_equal(op.stiffness, spacetime.operator(moved, alpha=20.0).stiffness)
    # The scaling law (docs/conventions.md, Property 5): W scales by s with alpha by s^2.
    assert np.allclose(op.stiffness.toarray(), 2.0 * fresh.stiffness.toarray(), rtol=1e-12, atol=1e-14)
