//! [`Vec3x8`]: 8 three-component vectors in SoA lanes, the lane twin of `glam::DVec3` as the
//! scalar code uses it — for directions (dot, cross, length) and for RGB radiance (component
//! products and FMAs; x, y, z are the three bands).

use glam::Vec3;
use std::ops::{Add, Mul, Sub};
use wide::f32x8;

/// 8 vectors (or RGB triplets) as three lanes of components (zero by default).
#[derive(Clone, Copy, Debug, Default)]
pub struct Vec3x8 {
    pub x: f32x8,
    pub y: f32x8,
    pub z: f32x8,
}

impl Vec3x8 {
    pub const ZERO: Vec3x8 = Vec3x8 {
        x: f32x8::ZERO,
        y: f32x8::ZERO,
        z: f32x8::ZERO,
    };

    #[inline(always)]
    pub const fn new(x: f32x8, y: f32x8, z: f32x8) -> Vec3x8 {
        Vec3x8 { x, y, z }
    }

    /// The same vector in every lane.
    #[inline(always)]
    pub fn splat(v: Vec3) -> Vec3x8 {
        Vec3x8::new(f32x8::splat(v.x), f32x8::splat(v.y), f32x8::splat(v.z))
    }

    /// The same lanes in every component.
    #[inline(always)]
    pub fn splat_lanes(v: f32x8) -> Vec3x8 {
        Vec3x8::new(v, v, v)
    }

    /// The vectors of 8 lanes.
    #[inline]
    pub fn from_lanes(v: [Vec3; 8]) -> Vec3x8 {
        Vec3x8::new(
            f32x8::from(v.map(|v| v.x)),
            f32x8::from(v.map(|v| v.y)),
            f32x8::from(v.map(|v| v.z)),
        )
    }

    /// The vector of lane `i`.
    #[inline]
    pub fn lane(&self, i: usize) -> Vec3 {
        Vec3::new(
            self.x.as_array_ref()[i],
            self.y.as_array_ref()[i],
            self.z.as_array_ref()[i],
        )
    }

    /// The components as an array `[x, y, z]`.
    #[inline(always)]
    pub fn to_array(self) -> [f32x8; 3] {
        [self.x, self.y, self.z]
    }

    /// `f` applied to each component.
    #[inline(always)]
    pub fn map(self, f: impl Fn(f32x8) -> f32x8) -> Vec3x8 {
        Vec3x8::new(f(self.x), f(self.y), f(self.z))
    }

    /// `f` applied to the components of `self` and `o` pairwise.
    #[inline(always)]
    pub fn zip_map(self, o: Vec3x8, f: impl Fn(f32x8, f32x8) -> f32x8) -> Vec3x8 {
        Vec3x8::new(f(self.x, o.x), f(self.y, o.y), f(self.z, o.z))
    }

    /// `x·o.x + (y·o.y + z·o.z)`, in two FMAs.
    #[inline(always)]
    pub fn dot(self, o: Vec3x8) -> f32x8 {
        self.x.mul_add(o.x, self.y.mul_add(o.y, self.z * o.z))
    }

    /// `self × o`.
    #[inline(always)]
    pub fn cross(self, o: Vec3x8) -> Vec3x8 {
        Vec3x8::new(
            self.y.mul_sub(o.z, self.z * o.y),
            self.z.mul_sub(o.x, self.x * o.z),
            self.x.mul_sub(o.y, self.y * o.x),
        )
    }

    /// `sqrt(self · self)`.
    #[inline(always)]
    pub fn length(self) -> f32x8 {
        self.dot(self).sqrt()
    }

    /// `self / |self|` (by one division and three products).
    #[inline(always)]
    pub fn normalize(self) -> Vec3x8 {
        self * (f32x8::ONE / self.length())
    }

    /// `self / |self|` by [`super::rsqrt_x8`] (within ~2e-7 of unit length; NaN for a zero
    /// vector): no division or square root.
    #[inline(always)]
    pub fn normalize_fast(self) -> Vec3x8 {
        self * super::rsqrt_x8(self.dot(self))
    }

    /// `self·m + a` component-wise, one FMA per component.
    #[inline(always)]
    pub fn mul_add(self, m: Vec3x8, a: Vec3x8) -> Vec3x8 {
        Vec3x8::new(
            self.x.mul_add(m.x, a.x),
            self.y.mul_add(m.y, a.y),
            self.z.mul_add(m.z, a.z),
        )
    }

    /// Per lane, `a` where `mask` is set and `b` elsewhere (a comparison mask, as `blend`).
    #[inline(always)]
    pub fn select(mask: f32x8, a: Vec3x8, b: Vec3x8) -> Vec3x8 {
        Vec3x8::new(
            mask.blend(a.x, b.x),
            mask.blend(a.y, b.y),
            mask.blend(a.z, b.z),
        )
    }
}

impl Add for Vec3x8 {
    type Output = Vec3x8;
    #[inline(always)]
    fn add(self, o: Vec3x8) -> Vec3x8 {
        Vec3x8::new(self.x + o.x, self.y + o.y, self.z + o.z)
    }
}

impl Sub for Vec3x8 {
    type Output = Vec3x8;
    #[inline(always)]
    fn sub(self, o: Vec3x8) -> Vec3x8 {
        Vec3x8::new(self.x - o.x, self.y - o.y, self.z - o.z)
    }
}

/// Component-wise product.
impl Mul for Vec3x8 {
    type Output = Vec3x8;
    #[inline(always)]
    fn mul(self, o: Vec3x8) -> Vec3x8 {
        Vec3x8::new(self.x * o.x, self.y * o.y, self.z * o.z)
    }
}

/// Every component times the lanes `k`.
impl Mul<f32x8> for Vec3x8 {
    type Output = Vec3x8;
    #[inline(always)]
    fn mul(self, k: f32x8) -> Vec3x8 {
        Vec3x8::new(self.x * k, self.y * k, self.z * k)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lane_operations_match_glam() {
        let a: [Vec3; 8] =
            std::array::from_fn(|i| Vec3::new(i as f32 - 3.5, 0.25 * i as f32, 2.0 - i as f32));
        let b: [Vec3; 8] = std::array::from_fn(|i| Vec3::new(1.0, -(i as f32), 0.5 + i as f32));
        let (va, vb) = (Vec3x8::from_lanes(a), Vec3x8::from_lanes(b));
        let close = |x: f32, y: f32| (x - y).abs() <= 1e-5 * (1.0 + y.abs());
        for i in 0..8 {
            assert!(close(va.dot(vb).as_array_ref()[i], a[i].dot(b[i])));
            assert!(va.cross(vb).lane(i).abs_diff_eq(a[i].cross(b[i]), 1e-5));
            assert!(close(va.length().as_array_ref()[i], a[i].length()));
            assert!(va.normalize().lane(i).abs_diff_eq(a[i].normalize(), 1e-6));
            assert_eq!((va * vb + va - vb).lane(i), a[i] * b[i] + a[i] - b[i]);
        }
    }
}
