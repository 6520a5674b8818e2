//! Mitsuba 3's `perspective` sensor: a pinhole camera looking along local
//! +z with +y up and local +x toward the image's *left* (Mitsuba's x-flip).

use crate::math::{Mat4, Ray, Vec2, Vec3};

/// Which image extent `fov` refers to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FovAxis {
    X,
    Y,
    Diagonal,
    Smaller,
    Larger,
}

/// A perspective pinhole camera.
#[derive(Clone, Debug, PartialEq)]
pub struct Camera {
    /// Camera to world (rigid; may include scale, which is ignored for directions).
    pub world_from_camera: Mat4,
    /// Full field of view in degrees along `fov_axis`.
    pub fov: f32,
    pub fov_axis: FovAxis,
    pub near_clip: f32,
    pub far_clip: f32,
}

impl Default for Camera {
    fn default() -> Self {
        // Mitsuba's default is a 50 mm lens on 36x24 mm, measured on the diagonal.
        let diag = (36.0f32 * 36.0 + 24.0 * 24.0).sqrt();
        Camera {
            world_from_camera: Mat4::IDENTITY,
            fov: 2.0 * (diag / (2.0 * 50.0)).atan().to_degrees(),
            fov_axis: FovAxis::Diagonal,
            near_clip: 0.01,
            far_clip: 10000.0,
        }
    }
}

impl Camera {
    /// tan(fov_x / 2) for an image of the given size.
    pub fn tan_half_fov_x(&self, width: u32, height: u32) -> f32 {
        let aspect = width as f32 / height as f32;
        let t = (0.5 * self.fov.to_radians()).tan();
        let axis = match self.fov_axis {
            FovAxis::Smaller if width <= height => FovAxis::X,
            FovAxis::Smaller => FovAxis::Y,
            FovAxis::Larger if width >= height => FovAxis::X,
            FovAxis::Larger => FovAxis::Y,
            a => a,
        };
        match axis {
            FovAxis::X => t,
            FovAxis::Y => t * aspect,
            // tan along the diagonal = sqrt(tx^2 + ty^2), ty = tx / aspect.
            _ => t / (1.0 + 1.0 / (aspect * aspect)).sqrt(),
        }
    }

    /// A generator of primary rays for an image of the given size.
    pub fn ray_generator(&self, width: u32, height: u32) -> RayGenerator {
        let tx = self.tan_half_fov_x(width, height);
        let ty = tx * height as f32 / width as f32;
        let m = self.world_from_camera;
        RayGenerator {
            origin: m.transform_point3(Vec3::ZERO),
            // Image x grows to the camera's local -x (Mitsuba's x-flip).
            right: m.transform_vector3(-Vec3::X).normalize() * tx,
            up: m.transform_vector3(Vec3::Y).normalize() * ty,
            forward: m.transform_vector3(Vec3::Z).normalize(),
            inv_size: Vec2::new(1.0 / width as f32, 1.0 / height as f32),
            near: self.near_clip,
            far: self.far_clip,
        }
    }
}

/// Precomputed primary-ray setup for one image size.
#[derive(Clone, Copy, Debug)]
pub struct RayGenerator {
    origin: Vec3,
    right: Vec3,
    up: Vec3,
    forward: Vec3,
    inv_size: Vec2,
    near: f32,
    far: f32,
}

impl RayGenerator {
    /// The ray through film position `p` in pixels ((0,0) top-left corner).
    /// The direction is unit length; t spans [near, far] along the optical
    /// axis as Mitsuba's clip planes do.
    pub fn generate(&self, p: Vec2) -> Ray {
        let ndc = p * self.inv_size * 2.0 - Vec2::ONE; // [-1,1], y down
        let d = self.forward + self.right * ndc.x - self.up * ndc.y;
        let len = d.length();
        let cos = 1.0 / len;
        Ray::new(self.origin, d / len, self.near / cos, self.far / cos)
    }

    /// [`RayGenerator::generate`] for 8 film positions (`p[0]` x, `p[1]`
    /// y) lane-wise, with the same operations per lane: the unit
    /// directions (before [`Ray::new`]'s `-0.0` fix), `tmin` and `tmax`.
    #[inline(always)]
    #[allow(clippy::type_complexity)]
    pub fn generate8(&self, p: &[[f32; 8]; 2]) -> ([[f32; 8]; 3], [f32; 8], [f32; 8]) {
        let (mut d, mut tmin, mut tmax) = ([[0.0f32; 8]; 3], [0.0f32; 8], [0.0f32; 8]);
        let (f, r, u) = (self.forward.to_array(), self.right.to_array(), self.up.to_array());
        for i in 0..8 {
            let nx = p[0][i] * self.inv_size.x * 2.0 - 1.0;
            let ny = p[1][i] * self.inv_size.y * 2.0 - 1.0;
            let v: [f32; 3] = std::array::from_fn(|a| (f[a] + r[a] * nx) - u[a] * ny);
            let len = ((v[0] * v[0]) + (v[1] * v[1]) + (v[2] * v[2])).sqrt();
            let cos = 1.0 / len;
            for a in 0..3 {
                d[a][i] = v[a] / len;
            }
            tmin[i] = self.near / cos;
            tmax[i] = self.far / cos;
        }
        (d, tmin, tmax)
    }

    /// The rays' common origin.
    pub fn origin(&self) -> Vec3 {
        self.origin
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `generate8` gives `generate`'s bits in every lane.
    #[test]
    fn generate8_matches_generate() {
        let cam = Camera {
            fov: 39.3,
            fov_axis: FovAxis::X,
            world_from_camera: Mat4::from_translation(Vec3::new(0.3, 1.0, 6.8)) * Mat4::from_rotation_y(2.9),
            ..Default::default()
        };
        let g = cam.ray_generator(96, 64);
        for k in 0..64 {
            let p: [[f32; 8]; 2] = [
                std::array::from_fn(|i| (k * 8 + i) as f32 * 0.187 % 96.0),
                std::array::from_fn(|i| (k * 5 + 3 * i) as f32 * 0.731 % 64.0),
            ];
            let (d, tmin, tmax) = g.generate8(&p);
            for i in 0..8 {
                let r = g.generate(Vec2::new(p[0][i], p[1][i]));
                let lane = Ray::new(g.origin(), Vec3::new(d[0][i], d[1][i], d[2][i]), tmin[i], tmax[i]);
                assert_eq!(r.o.to_array().map(f32::to_bits), lane.o.to_array().map(f32::to_bits));
                assert_eq!(r.d.to_array().map(f32::to_bits), lane.d.to_array().map(f32::to_bits));
                assert_eq!((r.tmin.to_bits(), r.tmax.to_bits()), (lane.tmin.to_bits(), lane.tmax.to_bits()));
            }
        }
    }

    #[test]
    fn mitsuba_x_flip_and_fov_axes() {
        // Mitsuba: film x = 0 gives direction (0.707, 0, 0.707) at fov 90.
        let cam = Camera {
            fov: 90.0,
            fov_axis: FovAxis::X,
            world_from_camera: Mat4::IDENTITY,
            ..Default::default()
        };
        let g = cam.ray_generator(64, 64);
        let r = g.generate(Vec2::new(0.0, 32.0));
        assert!((r.d - Vec3::new(0.70710677, 0.0, 0.70710677)).length() < 1e-5);
        // 200x100, fov 60 on y gives horizontal 98.2 degrees.
        let cam = Camera { fov: 60.0, fov_axis: FovAxis::Y, ..cam };
        let h = 2.0 * cam.tan_half_fov_x(200, 100).atan().to_degrees();
        assert!((h - 98.21).abs() < 0.01, "{h}");
        let cam = Camera { fov: 60.0, fov_axis: FovAxis::Diagonal, ..cam };
        let tx = cam.tan_half_fov_x(200, 100);
        let ty = tx / 2.0;
        assert!(((tx * tx + ty * ty).sqrt().atan().to_degrees() * 2.0 - 60.0).abs() < 1e-3);
    }
}
