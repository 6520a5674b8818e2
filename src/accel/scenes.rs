//! Fixed procedural scenes and ray sets for accel tests and benchmarks
//! (the scenes of `shared/refs/bvh-gap.md`, so numbers compare).

use super::{Accel, Primitive};
use crate::math::{Frame, Ray, Vec3};
use crate::render::sampler::Sampler;

/// A closed bumpy torus: `nu × nv` quads split into `2 nu nv` triangles,
/// `R = 1`, `r = 0.35 (1 + 0.08 sin 12u sin 6v)`, around the y axis. Grid
/// vertices are shared exactly between neighbouring triangles (also across
/// the seams), so the mesh is watertight.
pub fn bumpy_torus(nu: usize, nv: usize) -> Vec<Primitive> {
    use std::f32::consts::TAU;
    let vertex = |i: usize, j: usize| {
        let (u, v) = (TAU * (i % nu) as f32 / nu as f32, TAU * (j % nv) as f32 / nv as f32);
        let r = 0.35 * (1.0 + 0.08 * (12.0 * u).sin() * (6.0 * v).sin());
        let ring = 1.0 + r * v.cos();
        Vec3::new(ring * u.cos(), r * v.sin(), ring * u.sin())
    };
    let grid: Vec<Vec3> = (0..nu * nv).map(|k| vertex(k / nv, k % nv)).collect();
    let at = |i: usize, j: usize| grid[(i % nu) * nv + (j % nv)];
    let mut tris = Vec::with_capacity(2 * nu * nv);
    for i in 0..nu {
        for j in 0..nv {
            let (a, b, c, d) = (at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
            tris.push(Primitive::Triangle([a, b, c]));
            tris.push(Primitive::Triangle([a, c, d]));
        }
    }
    tris
}

/// Ray sets for a scene seen by a fixed camera.
pub struct RaySets {
    /// Pinhole camera rays, `w × h`, in 4×4 pixel tiles.
    pub camera: Vec<Ray>,
    /// One cosine-distributed bounce per camera hit, from the hit point
    /// offset along the geometric normal.
    pub bounce: Vec<Ray>,
    /// From the same points to a random point on a square light above the
    /// scene, `tmax` just short of it.
    pub shadow: Vec<Ray>,
}

/// Camera at `(0, 2.2, 2.6)` looking at the origin, 50° vertical field of
/// view, square image of `size²` pixels; bounce and shadow rays from the
/// camera hits found with `accel` (built over `prims`).
pub fn ray_sets(prims: &[Primitive], accel: &Accel, size: u32, seed: u64) -> RaySets {
    let eye = Vec3::new(0.0, 2.2, 2.6);
    let fwd = (-eye).normalize();
    let right = fwd.cross(Vec3::Y).normalize();
    let up = right.cross(fwd);
    let tan = (25.0f32).to_radians().tan();
    let mut camera = Vec::with_capacity((size * size) as usize);
    for ty in (0..size).step_by(4) {
        for tx in (0..size).step_by(4) {
            for y in ty..(ty + 4).min(size) {
                for x in tx..(tx + 4).min(size) {
                    let px = (2.0 * (x as f32 + 0.5) / size as f32 - 1.0) * tan;
                    let py = (1.0 - 2.0 * (y as f32 + 0.5) / size as f32) * tan;
                    let d = (fwd + px * right + py * up).normalize();
                    camera.push(Ray::new(eye, d, 0.0, f32::INFINITY));
                }
            }
        }
    }
    let mut bounce = Vec::new();
    let mut shadow = Vec::new();
    for (k, ray) in camera.iter().enumerate() {
        let Some(hit) = accel.intersect(ray) else { continue };
        let Primitive::Triangle(p) = prims[hit.prim as usize] else { continue };
        let mut n = (p[1] - p[0]).cross(p[2] - p[0]).normalize();
        if n.dot(ray.d) > 0.0 {
            n = -n;
        }
        let o = ray.at(hit.t) + 1e-4 * n;
        let mut s = Sampler::new(seed, k as u32, 0, 0);
        let (u1, u2) = (s.next_1d(), s.next_1d());
        let (r, phi) = (u1.sqrt(), std::f32::consts::TAU * u2);
        let local = Vec3::new(r * phi.cos(), r * phi.sin(), (1.0 - u1).max(0.0).sqrt());
        bounce.push(Ray::new(o, Frame::from_normal(n).to_world(local), 0.0, f32::INFINITY));
        let light = Vec3::new(4.0 * s.next_1d() - 2.0, 3.0, 4.0 * s.next_1d() - 2.0);
        let to = light - o;
        let dist = to.length();
        shadow.push(Ray::new(o, to / dist, 0.0, 0.9999 * dist));
    }
    RaySets { camera, bounce, shadow }
}

/// `n` rays from inside the tube of a [`bumpy_torus`] (`prims`): a third
/// aimed exactly at a triangle's first vertex, a third at an edge midpoint
/// (where leaks happen), a third in random directions.
pub fn inside_rays(prims: &[Primitive], n: usize, seed: u64) -> Vec<Ray> {
    let mut s = Sampler::new(seed, 0, 0, 0);
    let mut rays = Vec::with_capacity(n);
    for k in 0..n {
        let phi = std::f32::consts::TAU * s.next_1d();
        let o = Vec3::new(phi.cos(), 0.0, phi.sin())
            + 0.1 * Vec3::new(s.next_1d() - 0.5, s.next_1d() - 0.5, s.next_1d() - 0.5);
        let target = match (k % 3, prims[(s.next_u32() as usize) % prims.len()]) {
            (0, Primitive::Triangle(p)) => p[0],
            (1, Primitive::Triangle(p)) => 0.5 * (p[0] + p[2]),
            _ => o + Vec3::new(s.next_1d() - 0.5, s.next_1d() - 0.5, s.next_1d() - 0.5),
        };
        rays.push(Ray::new(o, target - o, 0.0, f32::INFINITY));
    }
    rays
}
