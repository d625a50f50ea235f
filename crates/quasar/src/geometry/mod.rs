//! Rays, frames, bounding boxes, shapes and the BVH over them.

pub mod aabb;
pub mod bvh;
#[cfg(target_arch = "x86_64")]
pub mod bvh8;
pub mod bvh_wide;
pub mod frame;
pub mod mesh_solid_angle;
pub mod parallelogram;
pub mod ray;
pub mod shape;
pub mod simd;
#[cfg(target_arch = "x86_64")]
pub mod simd8;
#[cfg(target_arch = "x86_64")]
pub mod sphere_cone8;
pub mod sphere_packet;
pub mod triangle;
pub mod triangle_packet;
// Its only user is the 8-wide layout, which exists on x86-64 alone.
#[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
mod wide_collapse;

pub use aabb::Aabb;
pub use bvh::Bvh;
pub use bvh_wide::WideBvh;
pub use frame::Frame;
pub use ray::Ray;
pub use shape::{Shape, ShapeGeometry, SurfaceHit};
