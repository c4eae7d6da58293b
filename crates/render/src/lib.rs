//! The patchtrace renderer, in the style of pbrt-v4: a scene file is loaded into patches
//! ([`scene`]), prepared for one intersection method under a BVH ([`accel`]), and rendered
//! ([`render`](mod@render)) by an [`integrator`] through a pinhole [`camera`] onto a
//! [`film`] that is written by [`output`]; [`stats`] reports what it cost, and [`phases`] where
//! the render's time went.
//!
//! Data flows one way: scene → accel → integrator → film → output.

#![warn(missing_docs)]

pub mod accel;
pub mod builtin;
pub mod camera;
pub mod film;
pub mod integrator;
pub mod light;
pub mod material;
pub mod output;
pub mod phases;
pub mod render;
pub mod sampler;
pub mod scene;
pub mod stats;
#[cfg(any(test, feature = "testing"))]
pub mod testing;
pub mod wide_bvh;

pub use accel::{
    Accel, AccelOptions, MemoryBudget, MemoryEstimate, Method, OverBudget, SurfaceHit,
    UnknownMethod,
};
pub use camera::Camera;
pub use film::{Aov, Film};
pub use integrator::IntegratorKind;
pub use light::{Light, Sky};
pub use material::{Color, Material};
pub use output::merge::{MergeError, merge};
pub use output::{
    Fingerprint, Format, FrameTag, Grid, OutputError, Piece, PieceInfo, TemporaryFiles, Window,
    write_image,
};
pub use phases::{Phase, PhaseTimes};
pub use render::{
    Progress, RenderOptions, TILE, crop_window, new_film, render, render_into, render_timed,
    trace_pixel_centres,
};
pub use sampler::Sampler;
pub use scene::{Object, Scene, SceneError};
pub use stats::{RayCounts, RenderCounters, Stats};
