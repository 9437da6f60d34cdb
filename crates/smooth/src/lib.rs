//! Implicit smoothing of whole mesh sequences with the 3D+t operator, and the baselines
//! it is measured against.
//!
//! The static implicit step of Desbrun et al. (1999), `(M + h L) X' = M X`, carried to
//! the 3D+t complex: one step solves
//!
//! `(M + h W) X' = M X`
//!
//! on every frame at once, `W` and `M` the 3D+t stiffness and mass of the current
//! positions (docs/operator.md), so that noise is smoothed in space and jitter in time
//! together, `alpha` trading one against the other: at large `alpha` the frames
//! decouple (paper Property 4.5) and each step tends to the per-frame step; at small
//! `alpha` the temporal couplings dominate. `h = s * mean_edge^2` makes the strength `s`
//! mean the same at any scale.
//!
//! | item | what |
//! |---|---|
//! | [`smooth`], [`SmoothOptions`], [`SmoothReport`] | the 3D+t implicit step, repeated `steps` times (the operator re-evaluated each time), fixed frames or vertices, volume preservation |
//! | [`smooth_per_frame`] | the static step on each frame alone (barycentric-dual stiffness and areas) |
//! | [`smooth_temporal`] | a Gaussian filter of every vertex's path (scipy's `gaussian_filter1d`, `reflect` ends) |
//! | [`add_noise`] | i.i.d. Gaussian noise, relative to the bounding-box diagonal, from a fixed seed |
//! | [`static_barycentric`] | a frame's barycentric-dual stiffness `W_s` and areas `A` |
//!
//! ```
//! use spacetime_geometry::fixtures;
//! use spacetime_smooth::{add_noise, smooth, Alpha, SmoothOptions};
//! let clean = fixtures::twisting_cylinder(6);
//! let noisy = add_noise(&clean, 0.003, 1)?;
//! let options = SmoothOptions { strength: 0.5, ..SmoothOptions::new(Alpha::Relative(1.0)) };
//! let (smoothed, report) = smooth(&noisy, &options)?;
//! assert_eq!(smoothed.n_frames(), 6);
//! assert_eq!(report.steps, 1);
//! # Ok::<(), spacetime_smooth::SmoothError>(())
//! ```

mod baselines;
mod error;
mod implicit;
mod means;
mod noise;

pub use baselines::{smooth_per_frame, smooth_temporal, static_barycentric};
pub use error::SmoothError;
pub use implicit::{smooth, Alpha, SmoothOptions, SmoothReport, SmoothTimings};
pub use noise::{add_noise, rms_error};
pub use spacetime_blocktri::SolverChoice;
