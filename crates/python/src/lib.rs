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
//! | `smooth`, `noise` | `smooth.rs` | `spacetime_smooth::smooth`, `add_noise` |
//! | `write_sequence`, `export_gltf`, `render` | `files.rs` | `spacetime_io`, `spacetime_viz` |

use pyo3::prelude::*;

mod edit;
mod error;
mod files;
mod operator;
mod progress;
mod sequence;
mod signals;
mod smooth;

pub use error::SpacetimeError;

/// Every Rust allocation of the extension (see Cargo.toml for why not the host's malloc).
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

/// mimalloc's `mi_option_purge_delay` (the same index in its v2 and v3 headers).
const MI_OPTION_PURGE_DELAY: libmimalloc_sys::mi_option_t = 15;
/// How long freed memory is kept for reuse before it goes back to the OS.
const PURGE_DELAY_MS: std::ffi::c_long = 50;

/// The extension module.
#[pymodule]
fn _spacetime(m: &Bound<'_, PyModule>) -> PyResult<()> {
    // Freed memory goes back to the OS after 50 ms, not mimalloc's default 10 ms: long
    // enough that blocks freed and reallocated across one build are reused (0 ms cost
    // 10% of a horse-gallop build), short enough that the peak stays near the live
    // data (measured in docs/python.md).
    // SAFETY: sets a process-wide mimalloc option; any value is valid at any time.
    unsafe { libmimalloc_sys::mi_option_set(MI_OPTION_PURGE_DELAY, PURGE_DELAY_MS) };
    m.add("SpacetimeError", m.py().get_type::<SpacetimeError>())?;
    m.add_class::<sequence::PySequence>()?;
    m.add_class::<operator::PyOperator>()?;
    m.add_class::<edit::PyEditor>()?;
    m.add_function(wrap_pyfunction!(sequence::read_sequence, m)?)?;
    m.add_function(wrap_pyfunction!(edit::edit, m)?)?;
    m.add_function(wrap_pyfunction!(smooth::smooth, m)?)?;
    m.add_function(wrap_pyfunction!(smooth::noise, m)?)?;
    m.add_function(wrap_pyfunction!(files::write_sequence, m)?)?;
    m.add_function(wrap_pyfunction!(files::export_gltf, m)?)?;
    m.add_function(wrap_pyfunction!(files::render, m)?)?;
    m.add_function(wrap_pyfunction!(files::view, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
