//! Shared scene builders for the DEM tests.
#![allow(dead_code)]

use glam::{DQuat, DVec3};
use krossa_dem::{Backend, BodyInit, CpuBackend, DemConfig, World};

/// Corners of a regular tetrahedron of edge `edge`, centroid at `c`, one face down
/// (z = c.z − h/4), apex up, turned by `turn` about z.
pub fn regular_tet(edge: f64, c: DVec3, rot: DQuat) -> [DVec3; 4] {
    let r = edge / 3f64.sqrt();
    let h = edge * (2.0f64 / 3.0).sqrt();
    let base = |k: f64| {
        let a = k * std::f64::consts::TAU / 3.0;
        DVec3::new(r * a.cos(), r * a.sin(), -h / 4.0)
    };
    [
        base(0.0),
        base(1.0),
        base(2.0),
        DVec3::new(0.0, 0.0, 0.75 * h),
    ]
    .map(|p| c + rot * p)
}

/// Box corners and outward triangles.
pub fn box_body(half: DVec3, c: DVec3, density: f64, r: f64) -> BodyInit {
    let v: Vec<DVec3> = (0..8)
        .map(|i| {
            c + DVec3::new(
                if i & 1 == 0 { -half.x } else { half.x },
                if i & 2 == 0 { -half.y } else { half.y },
                if i & 4 == 0 { -half.z } else { half.z },
            )
        })
        .collect();
    let quads = [
        [0, 2, 3, 1],
        [4, 5, 7, 6],
        [0, 1, 5, 4],
        [2, 6, 7, 3],
        [0, 4, 6, 2],
        [1, 3, 7, 5],
    ];
    let tris: Vec<[u32; 3]> = quads
        .iter()
        .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
        .collect();
    BodyInit::convex_polyhedron(v, &tris, r, density).unwrap()
}

/// No gravity, default rock.
pub fn free_config(dt: f64) -> DemConfig {
    DemConfig {
        time_step_s: dt,
        gravity_m_s2: DVec3::ZERO,
        ..Default::default()
    }
}

/// Soft rock on soft walls (E = 100 MPa, ν = 0.25) at dt = 10 µs, impacts up to 1 m/s,
/// in the domain `lo..hi`: quick multi-body scenes.
pub fn soft_config(lo: f64, hi: f64) -> DemConfig {
    let soft = krossa_contact::Material {
        young_modulus_pa: 1e8,
        poisson_ratio: 0.25,
    };
    DemConfig {
        time_step_s: 1e-5,
        body_material: soft,
        wall_material: soft,
        characteristic_speed_m_s: 1.0,
        domain_min_m: DVec3::splat(lo),
        domain_max_m: DVec3::splat(hi),
        ..Default::default()
    }
}

/// Runs `steps` steps on a single-threaded CPU backend.
pub fn run(world: &mut World, steps: u64) {
    CpuBackend::new(1).unwrap().advance(world, steps).unwrap();
}
