//! Numeric aliases so precision and the vector type live in one place.

/// Scalar type used throughout.
pub type Real = f64;
/// 3D point or vector (millimetres unless stated otherwise).
pub type Vec3 = nalgebra::Vector3<f64>;
/// 2D point in a panel's or sheet's plane.
pub type Vec2 = nalgebra::Vector2<f64>;

/// Axis-aligned bounding box.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aabb {
    /// Smallest corner.
    pub min: Vec3,
    /// Largest corner.
    pub max: Vec3,
}

impl Aabb {
    /// Box around a set of points; `None` when the set is empty.
    pub fn from_points<'a>(points: impl IntoIterator<Item = &'a Vec3>) -> Option<Aabb> {
        let mut it = points.into_iter();
        let first = *it.next()?;
        let mut b = Aabb {
            min: first,
            max: first,
        };
        for p in it {
            b.min = b.min.inf(p);
            b.max = b.max.sup(p);
        }
        Some(b)
    }

    /// Length of the box diagonal: the scale every closeness figure is divided by.
    pub fn diagonal(&self) -> Real {
        (self.max - self.min).norm()
    }
}
