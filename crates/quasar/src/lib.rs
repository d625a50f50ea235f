//! Quasar: a CPU Monte Carlo path tracer whose strength is sampling.
//!
//! The library has no command line, no terminal output and no global
//! state: it loads scenes ([`load`]), renders them ([`render`]) and reports
//! progress through callbacks and errors through [`error::Error`].
//!
//! ```
//! use quasar::load::{load_scene_str, LoadOptions};
//! use quasar::render::{render, RenderJob, RenderOptions};
//! use std::sync::atomic::AtomicBool;
//!
//! let xml = r#"<scene version="3.0.0">
//!   <sensor type="perspective">
//!     <film type="hdrfilm"><integer name="width" value="8"/><integer name="height" value="8"/></film>
//!   </sensor>
//!   <emitter type="constant"><rgb name="radiance" value="1"/></emitter>
//!   <shape type="sphere"><point name="center" x="0" y="0" z="5"/></shape>
//! </scene>"#;
//! let loaded = load_scene_str(xml, "inline.xml".as_ref(), &LoadOptions::default()).unwrap();
//! let job = loaded.job();
//! let options = RenderOptions { sample_range: (0, 4), tile_size: 8, time_limit: None };
//! let (film, stats) = render(&job, &options, &|_| {}, &AtomicBool::new(false));
//! assert_eq!(stats.samples, 8 * 8 * 4);
//! assert!(film.pixel_mean(4, 4).x > 0.0);
//! ```

// `!(x > 0.0)` is deliberate throughout: it also rejects NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod error;
pub mod film;
pub mod geometry;
pub mod integrator;
pub mod load;
pub mod render;
pub mod render_adaptive;
pub mod sampling;
pub mod scene;
pub mod study;

pub use error::{Error, Result};
