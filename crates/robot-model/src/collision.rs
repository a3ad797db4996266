//! Collision geometry from the URDF's `<collision>` elements, as plain data (shapes and their origins in the
//! link frame), for collision fixtures to turn into their own geometry.

use nalgebra::{Isometry3, Vector3};

use crate::error::{Error, link_error};
use crate::load::pose;

/// A collision shape in its own frame (the URDF's conventions: a cylinder's and a capsule's axis is z,
/// centred on the origin).
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// A sphere of this radius (m).
    Sphere {
        /// Radius (m).
        radius: f64,
    },
    /// A box of these full side lengths along x, y, z (m), centred on the origin.
    Box {
        /// Side lengths (m).
        size: Vector3<f64>,
    },
    /// A cylinder along z: `length` is its full height (m).
    Cylinder {
        /// Radius (m).
        radius: f64,
        /// Full height (m).
        length: f64,
    },
    /// A capsule along z (the `<capsule>` convention urdf-rs reads): a cylinder of height `length` capped by
    /// two hemispheres of the radius, so the segment between the caps' centres has length `length`.
    Capsule {
        /// Radius (m).
        radius: f64,
        /// Length of the segment between the caps' centres (m).
        length: f64,
    },
    /// A mesh file, kept as the URDF names it (`package://...` or a path), with its scale.
    Mesh {
        /// The file name as in the URDF.
        filename: String,
        /// Scale along x, y, z (1 when the URDF gives none).
        scale: Vector3<f64>,
    },
}

impl Shape {
    /// A box's half extents (what most geometry libraries take), `None` for other shapes.
    pub fn half_extents(&self) -> Option<Vector3<f64>> {
        match self {
            Shape::Box { size } => Some(size / 2.0),
            _ => None,
        }
    }
}

/// One `<collision>` element of a link: its shape and where it sits in the link frame.
#[derive(Debug, Clone, PartialEq)]
pub struct CollisionBody {
    /// The element's `name` attribute, if any.
    pub name: Option<String>,
    /// The shape's frame in the link frame (the element's `<origin>`).
    pub origin: Isometry3<f64>,
    /// The shape.
    pub shape: Shape,
}

/// The link's `<collision>` elements, checked: finite origins, dimensions finite and > 0 (a mesh's scale
/// finite and non-zero).
pub(crate) fn collision_bodies(link: &urdf_rs::Link) -> Result<Vec<CollisionBody>, Error> {
    link.collision
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let origin = pose(&c.origin).ok_or_else(|| {
                link_error(&link.name, format!("collision {i} has a non-finite origin"))
            })?;
            let positive = |what: &str, v: f64| {
                if v.is_finite() && v > 0.0 {
                    Ok(v)
                } else {
                    Err(link_error(
                        &link.name,
                        format!("collision {i}: {what} is {v}, must be finite and > 0"),
                    ))
                }
            };
            let shape = match &c.geometry {
                urdf_rs::Geometry::Sphere { radius } => Shape::Sphere {
                    radius: positive("sphere radius", *radius)?,
                },
                urdf_rs::Geometry::Box { size } => {
                    let [x, y, z] = size.0;
                    Shape::Box {
                        size: Vector3::new(
                            positive("box size x", x)?,
                            positive("box size y", y)?,
                            positive("box size z", z)?,
                        ),
                    }
                }
                urdf_rs::Geometry::Cylinder { radius, length } => Shape::Cylinder {
                    radius: positive("cylinder radius", *radius)?,
                    length: positive("cylinder length", *length)?,
                },
                urdf_rs::Geometry::Capsule { radius, length } => Shape::Capsule {
                    radius: positive("capsule radius", *radius)?,
                    length: positive("capsule length", *length)?,
                },
                urdf_rs::Geometry::Mesh { filename, scale } => {
                    let scale = scale.map_or(Vector3::repeat(1.0), |s| Vector3::from(s.0));
                    if !scale.iter().all(|v| v.is_finite() && *v != 0.0) {
                        return Err(link_error(
                            &link.name,
                            format!(
                                "collision {i}: mesh scale {scale:?} must be finite and non-zero"
                            ),
                        ));
                    }
                    Shape::Mesh {
                        filename: filename.clone(),
                        scale,
                    }
                }
            };
            Ok(CollisionBody {
                name: c.name.clone(),
                origin,
                shape,
            })
        })
        .collect()
}
