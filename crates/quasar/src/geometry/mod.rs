//! Rays, frames, bounding boxes, shapes and the BVH over them.

pub mod aabb;
pub mod bvh;
pub mod bvh_wide;
pub mod frame;
pub mod ray;
pub mod shape;
pub mod simd;
pub mod triangle;
pub mod triangle_packet;

pub use aabb::Aabb;
pub use bvh::Bvh;
pub use bvh_wide::WideBvh;
pub use frame::Frame;
pub use ray::Ray;
pub use shape::{Shape, ShapeGeometry, SurfaceHit};
