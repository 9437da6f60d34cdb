//! The `spacetime` Python package's extension module, `spacetime._spacetime`: thin
//! bindings over the workspace's crates. The public API, its argument conversion and
//! its docs live in `python/spacetime/__init__.py` (docs/python.md); every function
//! here releases the GIL while it computes and raises `SpacetimeError` with the CLI's
//! one-line message.
//!
//! | Python | here | built on |
//! |---|---|---|
//! | `Sequence`, `read_sequence`, `Sequence.info` | `sequence.rs` | `spacetime_io::read_sequence`, `SequenceInfo` |
//! | `Operator` | `operator.rs` | `spacetime_dec::SpacetimeOperator` |
//! | `edit` | `edit.rs` | `spacetime_arap::run_edit` |
//! | `write_sequence`, `export_gltf`, `render` | `files.rs` | `spacetime_io`, `spacetime_viz` |

use pyo3::prelude::*;

mod edit;
mod error;
mod files;
mod operator;
mod sequence;

pub use error::SpacetimeError;

/// The extension module.
#[pymodule]
fn _spacetime(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("SpacetimeError", m.py().get_type::<SpacetimeError>())?;
    m.add_class::<sequence::PySequence>()?;
    m.add_class::<operator::PyOperator>()?;
    m.add_function(wrap_pyfunction!(sequence::read_sequence, m)?)?;
    m.add_function(wrap_pyfunction!(edit::edit, m)?)?;
    m.add_function(wrap_pyfunction!(files::write_sequence, m)?)?;
    m.add_function(wrap_pyfunction!(files::export_gltf, m)?)?;
    m.add_function(wrap_pyfunction!(files::render, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
