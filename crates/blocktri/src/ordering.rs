//! Fill-reducing orderings for the sparse Cholesky factorisation.

use crate::BlockTriError;
use faer::sparse::SymbolicSparseColMatRef;

/// The fill-reducing ordering of a sparse Cholesky analysis ([`crate::CholeskySymbolic`]).
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub enum Ordering {
    /// METIS nested dissection (`METIS_NodeND`). On space-time product graphs it fills
    /// about three times less than AMD (docs/solvers.md).
    #[default]
    NestedDissection,
    /// faer's approximate minimum degree.
    Amd,
    /// Both of the above, keeping the one whose factor has fewer entries (as CHOLMOD's
    /// default tries several orderings and keeps the best). On a single frame of a
    /// coarse capture AMD can win (horse-gallop: 155 k against 179 k entries); on
    /// finer meshes and on whole sequences nested dissection does.
    LeastFill,
    /// No reordering.
    Natural,
    /// A given permutation: `perm[new] = old`.
    Custom(Vec<usize>),
}

/// METIS nested dissection of the graph of a symmetric sparse pattern (both triangles
/// or one; the diagonal ignored), renumbered in a postorder of its elimination tree.
/// Returns `perm` with `perm[new] = old`, faer's forward permutation.
///
/// The postorder keeps the fill exactly and puts every chain of the elimination tree
/// on consecutive columns, where a supernodal factorisation finds its supernodes
/// (CHOLMOD postorders its METIS orderings too). METIS's own numbering leaves chains
/// split: on the 19 x 10,242 ellipsoid the factorisation took 1.4 times as long
/// (docs/solvers.md).
pub fn nested_dissection(pattern: SymbolicSparseColMatRef<'_, usize>) -> Result<Vec<usize>, BlockTriError> {
    let n = pattern.nrows();
    if n == 0 {
        return Ok(Vec::new());
    }
    let graph = Graph::symmetric(pattern);
    if graph.adjncy.is_empty() {
        return Ok((0..n).collect());
    }
    let perm = metis_node_nd(&graph)?;
    Ok(postordered(&graph, perm))
}

/// An undirected graph in CSR form (METIS's `xadj`, `adjncy`): every edge both ways,
/// no self-loops, each neighbour list sorted and without repeats.
struct Graph {
    xadj: Vec<usize>,
    adjncy: Vec<usize>,
}

impl Graph {
    /// The graph of a symmetric pattern, whichever triangles it stores.
    fn symmetric(pattern: SymbolicSparseColMatRef<'_, usize>) -> Self {
        let n = pattern.nrows();
        let mut degree = vec![0usize; n];
        let edges = || {
            (0..n)
                .flat_map(move |j| pattern.row_idx_of_col_raw(j).iter().filter(move |&&i| i != j).map(move |&i| (i, j)))
        };
        for (i, j) in edges() {
            degree[i] += 1;
            degree[j] += 1;
        }
        let mut xadj = Vec::with_capacity(n + 1);
        xadj.push(0);
        for d in &degree {
            xadj.push(xadj[xadj.len() - 1] + d);
        }
        let mut fill = xadj[..n].to_vec();
        let mut adjncy = vec![0usize; xadj[n]];
        for (i, j) in edges() {
            adjncy[fill[i]] = j;
            fill[i] += 1;
            adjncy[fill[j]] = i;
            fill[j] += 1;
        }
        // Both triangles stored: every edge came twice. Sorted and deduplicated.
        let mut out_xadj = Vec::with_capacity(n + 1);
        out_xadj.push(0);
        let mut out = Vec::with_capacity(adjncy.len());
        for v in 0..n {
            let list = &mut adjncy[xadj[v]..xadj[v + 1]];
            list.sort_unstable();
            let start = out.len();
            for &u in list.iter() {
                if out.len() == start || out[out.len() - 1] != u {
                    out.push(u);
                }
            }
            out_xadj.push(out.len());
        }
        Self { xadj: out_xadj, adjncy: out }
    }

    fn neighbours(&self, v: usize) -> &[usize] {
        &self.adjncy[self.xadj[v]..self.xadj[v + 1]]
    }
}

/// `METIS_NodeND` with its default options: `perm[new] = old`.
fn metis_node_nd(graph: &Graph) -> Result<Vec<usize>, BlockTriError> {
    let n = graph.xadj.len() - 1;
    let mut xadj: Vec<i32> = graph.xadj.iter().map(|&x| to_idx(x)).collect::<Result<_, _>>()?;
    let mut adjncy: Vec<i32> = graph.adjncy.iter().map(|&x| to_idx(x)).collect::<Result<_, _>>()?;
    let mut nvtxs = to_idx(n)?;
    let mut perm = vec![0i32; n];
    let mut iperm = vec![0i32; n];
    // METIS draws from one process-wide random stream, reseeded at each call: two calls
    // at once interleave their draws and give orderings (and so factors) that differ
    // from run to run. One call at a time keeps every ordering reproducible.
    static METIS: std::sync::Mutex<()> = std::sync::Mutex::new(());
    let _one_at_a_time = METIS.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
    // SAFETY: the arrays are a valid symmetric CSR graph of `n` vertices without
    // self-loops, and `perm`, `iperm` hold `n` entries; METIS reads `options = NULL`
    // as its defaults.
    let status = unsafe {
        metis_sys::METIS_NodeND(
            &mut nvtxs,
            xadj.as_mut_ptr(),
            adjncy.as_mut_ptr(),
            std::ptr::null_mut(),
            std::ptr::null_mut(),
            perm.as_mut_ptr(),
            iperm.as_mut_ptr(),
        )
    };
    if status != metis_sys::rstatus_et_METIS_OK {
        return Err(BlockTriError::Ordering(format!("METIS_NodeND returned status {status}")));
    }
    Ok(perm.into_iter().map(|p| p as usize).collect())
}

/// `perm` renumbered in a postorder of the elimination tree of the graph so ordered
/// (children in increasing order, roots in increasing order): `perm[post[k]]`.
fn postordered(graph: &Graph, perm: Vec<usize>) -> Vec<usize> {
    const NONE: usize = usize::MAX;
    let n = perm.len();
    let mut inv = vec![0; n];
    for (new, &old) in perm.iter().enumerate() {
        inv[old] = new;
    }
    // The elimination tree (Liu's algorithm, with path compression through `ancestor`).
    let (mut parent, mut ancestor) = (vec![NONE; n], vec![NONE; n]);
    for j in 0..n {
        for &neighbour in graph.neighbours(perm[j]) {
            let mut i = inv[neighbour];
            if i >= j {
                continue;
            }
            while ancestor[i] != NONE && ancestor[i] != j {
                let next = ancestor[i];
                ancestor[i] = j;
                i = next;
            }
            if ancestor[i] == NONE {
                ancestor[i] = j;
                parent[i] = j;
            }
        }
    }
    // Children lists, lowest first; a depth-first search from each root.
    let (mut head, mut next) = (vec![NONE; n], vec![NONE; n]);
    for j in (0..n).rev() {
        if parent[j] != NONE {
            next[j] = head[parent[j]];
            head[parent[j]] = j;
        }
    }
    let mut post = Vec::with_capacity(n);
    let mut stack = Vec::new();
    for root in (0..n).filter(|&j| parent[j] == NONE) {
        stack.push(root);
        while let Some(&top) = stack.last() {
            match head[top] {
                NONE => {
                    stack.pop();
                    post.push(top);
                }
                child => {
                    head[top] = next[child];
                    stack.push(child);
                }
            }
        }
    }
    post.into_iter().map(|k| perm[k]).collect()
}

fn to_idx(x: usize) -> Result<i32, BlockTriError> {
    i32::try_from(x).map_err(|_| BlockTriError::Ordering(format!("{x} exceeds METIS's 32-bit indices")))
}
