//! Benchmark scenes, shared by the criterion benches and `krossa bench`.

use glam::{DQuat, DVec3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::{BodyInit, DemConfig, DemError, ShapeKind, WallMotion, WallSpec, World, rock_body};

fn bench_config(dt_s: f64) -> DemConfig {
    DemConfig {
        time_step_s: dt_s,
        characteristic_speed_m_s: 1.0,
        domain_min_m: DVec3::splat(-10.0),
        domain_max_m: DVec3::splat(10.0),
        ..Default::default()
    }
}

fn stable(mut cfg: DemConfig, walls: &[WallSpec], bodies: &[BodyInit]) -> Result<World, DemError> {
    let walls: Vec<_> = walls
        .iter()
        .map(WallSpec::build)
        .collect::<Result<_, _>>()?;
    cfg.allow_unstable_time_step = true;
    let probe = World::new(cfg.clone(), walls.clone(), bodies.to_vec())?;
    cfg.time_step_s = probe.stable_time_step().unwrap_or(cfg.time_step_s);
    cfg.allow_unstable_time_step = false;
    World::new(cfg, walls, bodies.to_vec())
}

/// The corners of the 6 tetrahedra of the Kuhn triangulation of the cube of side `cube_m`
/// at `o` (each from `o` to the opposite corner, one axis at a time).
pub fn kuhn_tetrahedra(o: DVec3, cube_m: f64) -> [[DVec3; 4]; 6] {
    let perms = [
        [0, 1, 2],
        [0, 2, 1],
        [1, 0, 2],
        [1, 2, 0],
        [2, 0, 1],
        [2, 1, 0],
    ];
    perms.map(|p| {
        let mut c = [o; 4];
        let mut cur = DVec3::ZERO;
        for (s, &axis) in p.iter().enumerate() {
            cur[axis] = cube_m;
            c[s + 1] = o + cur;
        }
        c
    })
}

/// A flat "voxel disc" for Brazilian-like tests: the cubes of side `cube_m` of one
/// layer (z in [0, cube_m]) whose centres lie within `radius_m` of the z axis, each cut
/// into the 6 tetrahedra of its Kuhn triangulation ([`kuhn_tetrahedra`]). Every cube
/// uses the same triangulation, so the mesh is conforming (each interior face shared by
/// exactly two elements, nodes shared by index) and bonds across every shared face, as a
/// bonded rock's mesh does; elements positively oriented. Its outline is a staircase
/// approximation of the disc (the GPU parity tests need a small bonded disc, not the
/// Brazilian test's structured mesh, which lives in `krossa_validation`).
pub fn voxel_disc(radius_m: f64, cube_m: f64) -> krossa_geometry::TetMesh {
    let n = (radius_m / cube_m).ceil() as i64;
    let mut index: std::collections::BTreeMap<[i64; 3], u32> = Default::default();
    let mut nodes = Vec::new();
    let mut tets = Vec::new();
    for ix in -n..n {
        for iy in -n..n {
            let centre = (DVec3::new(ix as f64, iy as f64, 0.0) + 0.5) * cube_m;
            if centre.x.hypot(centre.y) > radius_m {
                continue;
            }
            let o = DVec3::new(ix as f64, iy as f64, 0.0) * cube_m;
            for corners in kuhn_tetrahedra(o, cube_m) {
                let mut tet = corners.map(|c| {
                    let key = (c / cube_m).round().to_array().map(|x| x as i64);
                    *index.entry(key).or_insert_with(|| {
                        nodes.push(c.to_array());
                        nodes.len() as u32 - 1
                    })
                });
                let [a, b, c, d] = tet.map(|i| nodes[i as usize]);
                if krossa_geometry::signed_tet_volume(a, b, c, d) < 0.0 {
                    tet.swap(2, 3);
                }
                tets.push(tet);
            }
        }
    }
    krossa_geometry::TetMesh { nodes, tets }
}

/// A dense bed of loose (unbonded) tetrahedral elements: `n³` cubes of side `cube_m`,
/// each cut into the 6 tetrahedra of its Kuhn triangulation, so the dilated elements tile
/// the box with face-to-face contact everywhere (the contact count of a settled bed or
/// more), under gravity in a closed box, rock properties (E = 76 GPa), r = 0.5 mm,
/// dt = dt_c. 6 n³ elements. The cores are those of r = 0.5 mm but the bodies are dilated
/// by r (1 + 10⁻⁴), so every tile face carries a real overlap of 0.1 µm (about that of
/// the lower layers of a settled bed of this height under gravity) rather than a
/// zero-overlap touch whose contact count would hang on round-off.
///
/// # Errors
/// Construction errors (none for sane sizes).
pub fn tetrahedra_bed(n: usize, cube_m: f64) -> Result<World, DemError> {
    let r = 5e-4;
    let mut bodies = Vec::with_capacity(6 * n * n * n);
    for i in 0..n {
        for j in 0..n {
            for k in 0..n {
                let o = DVec3::new(i as f64, j as f64, k as f64) * cube_m;
                for c in kuhn_tetrahedra(o, cube_m) {
                    let mut body = BodyInit::tetrahedron(c, r, 2700.0)?;
                    body.dilation_radius_m = r * (1.0 + 1e-4);
                    bodies.push(body);
                }
            }
        }
    }
    let side = n as f64 * cube_m;
    let walls = [WallSpec::Box {
        name: "box".into(),
        min_m: DVec3::splat(-r),
        max_m: DVec3::splat(side + r),
        open_top: false,
        motion: WallMotion::Fixed,
        wear_coefficient_per_pa: 0.0,
    }];
    stable(bench_config(1e-7), &walls, &bodies)
}

/// A random stretch (1 to 1.3 per axis) and rotation of a template rock.
fn stretch_and_turn(rng: &mut ChaCha8Rng) -> (DVec3, DQuat) {
    let stretch = DVec3::new(
        rng.random_range(1.0..1.3),
        rng.random_range(1.0..1.3),
        rng.random_range(1.0..1.3),
    );
    let axis = DVec3::new(rng.random(), rng.random(), rng.random()) - 0.5;
    let q = DQuat::from_axis_angle(
        axis.normalize_or(DVec3::Z),
        rng.random_range(0.0..std::f64::consts::TAU),
    );
    (stretch, q)
}

/// `n³` rigid icosahedral rocks (20 faces, randomly stretched up to 1.3 and rotated) of
/// size `size_m` on a lattice in a closed box, falling at 0.5 m/s under gravity (run it
/// for ~0.1 s, see [`settle`], and the bed is compacted onto the floor), r = 0.5 mm,
/// rock properties, dt = dt_c.
///
/// # Errors
/// Construction errors.
pub fn hull_bed(n: usize, size_m: f64, seed: u64) -> Result<World, DemError> {
    let r = 5e-4;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let pitch = size_m + 2.0 * r + 1e-5;
    let mut bodies = Vec::with_capacity(n * n * n);
    for i in 0..n {
        for j in 0..n {
            for k in 0..n {
                let c = (DVec3::new(i as f64, j as f64, k as f64) + 0.5) * pitch;
                let (stretch, q) = stretch_and_turn(&mut rng);
                bodies.push(rock_body(
                    ShapeKind::Icosahedron,
                    size_m,
                    stretch,
                    q,
                    c,
                    r,
                    2700.0,
                )?);
            }
        }
    }
    let side = n as f64 * pitch;
    let walls = [WallSpec::Box {
        name: "box".into(),
        min_m: DVec3::splat(-1e-5),
        max_m: DVec3::splat(side + 1e-5),
        open_top: false,
        motion: WallMotion::Fixed,
        wear_coefficient_per_pa: 0.0,
    }];
    stable(bench_config(1e-7), &walls, &bodies)
}

/// Two 2 cm tetrahedra bonded on their equilateral face (normal (1, 1, 1)/√3), offset by
/// `o` (m): the bonded rock of [`bonded_pairs_bed`] and of the GPU parity tests.
pub fn bonded_pair(o: [f64; 3]) -> krossa_geometry::TetMesh {
    let nodes = [
        [0.0, 0.0, 0.0],
        [0.02, 0.0, 0.0],
        [0.0, 0.02, 0.0],
        [0.0, 0.0, 0.02],
        [0.02, 0.02, 0.02],
    ];
    krossa_geometry::TetMesh {
        nodes: nodes
            .iter()
            .map(|p| [p[0] + o[0], p[1] + o[1], p[2] + o[2]])
            .collect(),
        tets: vec![[0, 1, 2, 3], [4, 1, 3, 2]],
    }
}

/// A bed of `n³` bonded rocks of two tetrahedra each ([`bonded_pair`]: 2 cm
/// tetrahedra bonded on their equilateral face, r = 0.5 mm, the paper's Table 1 bond
/// law), 5 cm apart on a lattice so no two rocks are candidates, each rock's elements
/// moving apart along the face normal at ±0.5 m/s (the bonds vibrate elastically), under
/// gravity, dt = 0.8 dt_c (bond limited). `2 n³` elements, no contacts: the bed the GPU
/// backend steps whole today (integration and bond law), and at n = 80 its ≥ 1M-element
/// bed (1,024,000 elements).
///
/// # Errors
/// Construction errors (none for sane sizes).
pub fn bonded_pairs_bed(n: usize) -> Result<World, DemError> {
    let spacing = 0.05;
    let mut mesh = krossa_geometry::TetMesh {
        nodes: Vec::with_capacity(5 * n * n * n),
        tets: Vec::with_capacity(2 * n * n * n),
    };
    for i in 0..n {
        for j in 0..n {
            for k in 0..n {
                let base = mesh.nodes.len() as u32;
                let pair = bonded_pair([i, j, k].map(|c| c as f64 * spacing));
                mesh.nodes.extend(pair.nodes);
                mesh.tets
                    .extend(pair.tets.iter().map(|t| t.map(|v| v + base)));
            }
        }
    }
    let r = 5e-4;
    let law = krossa_fracture::BondMaterial::paper_table1().spring_law(r)?;
    let mut cfg = bench_config(1e-9);
    cfg.allow_unstable_time_step = true;
    let mut world = World::new(cfg, vec![], vec![])?;
    world.add_bonded_rock(&mesh, r, 2700.0, &law, DVec3::ZERO, DVec3::ZERO)?;
    let dt = 0.8 * world.stable_time_step().unwrap_or(1e-8);
    world.config.time_step_s = dt;
    world.config.allow_unstable_time_step = false;
    let normal = DVec3::ONE.normalize();
    for e in 0..mesh.tets.len() {
        let sign = if e % 2 == 0 { -0.5 } else { 0.5 };
        world.set_velocity(e, sign * normal, DVec3::ZERO);
    }
    Ok(world)
}

/// Rocks of the paper's full-feed chamber (Table 2: 17,220 elements = 140 × 123).
pub const PAPER_CHAMBER_ROCKS: usize = 140;

/// A chamber-sized bed of bonded rocks, like the paper's full-feed chamber in what the
/// step does (not in its geometry): `rocks` generated rocks (sieve size 0.1 m, four
/// shapes turned at random, each meshed to `elements` tetrahedra, Table 1's n_b = 123;
/// r = 0.5 mm and Table 1's bond law, as the paper) on a lattice of 7 × 5 columns,
/// their dilated bounding spheres 1 mm apart, in a closed box whose floor and sides are
/// 1 mm from the nearest sphere; under gravity and falling at 0.5 m/s, each rock turning
/// at 5 rad/s (the bonds vibrate); dt = dt_c of the bonds and contacts. The element
/// pairs across neighbouring rocks' facing surfaces are candidates (within the skin) and
/// go through the narrow phase every step, though the rocks start apart: a packed
/// chamber's contacts would make its step dearer. At `rocks` = [`PAPER_CHAMBER_ROCKS`]
/// and 123 elements: about 17,220 elements (the mesher meets a count within ±10 %).
///
/// # Errors
/// Fewer than four shapes the mesher can bring to `elements` among the rocks of seeds 1
/// to 32, construction errors.
pub fn rock_bed(rocks: usize, elements: usize) -> Result<World, DemError> {
    use krossa_geometry::{MeshOptions, RockShape, generate_rock, mesh_convex_to_count};
    let r = 5e-4;
    let shape = RockShape {
        sieve_size_m: 0.1,
        ..RockShape::default()
    };
    // Four template rocks, each centred on its vertex centroid.
    let mut templates = Vec::with_capacity(4);
    let mut seed = 0u64;
    while templates.len() < 4 {
        if seed >= 32 {
            return Err(DemError::InvalidConfig(format!(
                "rock bed: no rock of {elements} elements could be meshed from 32 seeds"
            )));
        }
        seed += 1;
        let Ok(hull) = generate_rock(&shape, seed) else {
            continue;
        };
        let options = MeshOptions {
            seed,
            min_inradius_m: r,
            ..MeshOptions::default()
        };
        let Ok(counted) = mesh_convex_to_count(&hull, elements, &options) else {
            continue;
        };
        let nodes: Vec<DVec3> = counted
            .mesh
            .nodes
            .iter()
            .map(|p| DVec3::from_array(*p))
            .collect();
        let c = nodes.iter().copied().sum::<DVec3>() / nodes.len() as f64;
        let radius = nodes.iter().map(|p| (*p - c).length()).fold(0.0, f64::max);
        templates.push((
            nodes.iter().map(|p| *p - c).collect::<Vec<_>>(),
            counted.mesh.tets,
            radius,
        ));
    }
    let reach = templates.iter().map(|t| t.2).fold(0.0, f64::max) + r;
    let pitch = 2.0 * reach + 1e-3;
    let (nx, ny) = (7usize, 5usize);
    let layers = rocks.div_ceil(nx * ny).max(1);
    let law = krossa_fracture::BondMaterial::paper_table1().spring_law(r)?;
    let mut cfg = bench_config(1e-9);
    cfg.gravity_m_s2 = DVec3::new(0.0, 0.0, -9.81);
    cfg.allow_unstable_time_step = true;
    let gap = 1e-3;
    let walls = vec![
        WallSpec::Box {
            name: "box".into(),
            min_m: DVec3::ZERO,
            max_m: DVec3::new(nx as f64, ny as f64, layers as f64) * pitch + DVec3::splat(gap),
            open_top: false,
            motion: WallMotion::Fixed,
            wear_coefficient_per_pa: 0.0,
        }
        .build()?,
    ];
    // All rocks as one mesh (their node sets are disjoint, so only each rock's own faces
    // are bonded) added in one call, then each rock's rigid motion set element by element.
    let mut mesh = krossa_geometry::TetMesh {
        nodes: Vec::new(),
        tets: Vec::new(),
    };
    let mut motions = Vec::with_capacity(rocks);
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for k in 0..rocks {
        let (i, j, l) = (k % nx, k / nx % ny, k / (nx * ny));
        let centre = DVec3::splat(gap + reach) + DVec3::new(i as f64, j as f64, l as f64) * pitch;
        let (nodes, tets, _) = &templates[k % templates.len()];
        let (_, q) = stretch_and_turn(&mut rng);
        let base = mesh.nodes.len() as u32;
        mesh.nodes
            .extend(nodes.iter().map(|p| (q * *p + centre).to_array()));
        mesh.tets.extend(tets.iter().map(|t| t.map(|v| v + base)));
        let spin = DVec3::new(rng.random(), rng.random(), rng.random()) - 0.5;
        motions.push((tets.len(), centre, 5.0 * spin.normalize_or(DVec3::Z)));
    }
    let mut world = World::new(cfg, walls, vec![])?;
    world.add_bonded_rock(&mesh, r, 2700.0, &law, DVec3::ZERO, DVec3::ZERO)?;
    let mut e = 0;
    for (n, centre, omega) in motions {
        for _ in 0..n {
            let x = world.bodies().position[e];
            world.set_velocity(
                e,
                DVec3::new(0.0, 0.0, -0.5) + omega.cross(x - centre),
                omega,
            );
            e += 1;
        }
    }
    world.config.time_step_s = world.stable_time_step().unwrap_or(1e-8);
    world.config.allow_unstable_time_step = false;
    Ok(world)
}

/// Throughput of `steps` steps of `world` on `backend`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Throughput {
    /// Bodies (elements or rocks) in the world.
    pub bodies: usize,
    /// Steps timed.
    pub steps: u64,
    /// Wall-clock seconds.
    pub seconds: f64,
    /// bodies × steps / seconds.
    pub element_steps_per_s: f64,
    /// Where the time went.
    pub phases: crate::PhaseTimes,
    /// Live feature contacts at the end (body-body, body-wall).
    pub contacts: (usize, usize),
    /// Broad-phase rebuilds during the timed steps.
    pub rebuilds: u64,
}

/// Advances `world` by `steps` steps and measures the throughput.
///
/// # Errors
/// Whatever the steps report.
pub fn measure(
    world: &mut World,
    backend: &mut dyn crate::Backend,
    steps: u64,
) -> Result<Throughput, DemError> {
    backend.reset_phase_times();
    let rebuilds0 = world.state().events.rebuilds;
    let t = std::time::Instant::now();
    backend.advance(world, steps)?;
    let seconds = t.elapsed().as_secs_f64();
    let bodies = world.bodies().len();
    Ok(Throughput {
        rebuilds: world.state().events.rebuilds - rebuilds0,
        bodies,
        steps,
        seconds,
        element_steps_per_s: bodies as f64 * steps as f64 / seconds,
        phases: backend.phase_times(),
        contacts: world.contact_counts(),
    })
}

/// Advances `world` by `seconds` of simulated time (e.g. to compact a bed before timing).
///
/// # Errors
/// Whatever the steps report.
pub fn settle(
    world: &mut World,
    backend: &mut dyn crate::Backend,
    seconds: f64,
) -> Result<(), DemError> {
    let steps = (seconds / world.config().time_step_s).round() as u64;
    backend.advance(world, steps)
}

/// Eight free bodies colliding in free space (no walls, no gravity), for the GPU
/// backend's contact parity: four pairs, each an icosahedral rock (1 cm, stretched up to
/// 1.3 and turned, seeded) and a tetrahedral element (1.2 cm legs) facing it with a face,
/// their cores 0.3 mm + 2 r apart along x, off the element's centre and with sideways
/// velocities so that the impacts turn the bodies and the contacts slide,
/// closing at 1 to 2.5 m/s and spun; the pairs are 1.2 cm apart in y, so the bodies
/// thrown sideways meet their neighbours. r = 0.5 mm, rock properties, dt = dt_c.
///
/// # Errors
/// Construction errors (none).
pub fn colliding_bodies() -> Result<World, DemError> {
    let r = 5e-4;
    let mut rng = ChaCha8Rng::seed_from_u64(13);
    let mut bodies = Vec::with_capacity(8);
    for k in 0..4 {
        let y = 0.012 * k as f64;
        let z = 0.001 * (k as f64 - 1.5);
        let (stretch, q) = stretch_and_turn(&mut rng);
        let mut rock = rock_body(
            ShapeKind::Icosahedron,
            0.01,
            stretch,
            q,
            DVec3::new(0.0, y, z),
            r,
            2700.0,
        )?;
        // Its core's right end 0.15 mm + r left of x = 0.
        let x_max = rock
            .core_vertices_m
            .iter()
            .map(|v| v.x)
            .fold(f64::MIN, f64::max);
        let shift = DVec3::new(-(x_max + r + 0.00015), 0.0, 0.0);
        for v in &mut rock.core_vertices_m {
            *v += shift;
        }
        rock.center_of_mass_m += shift;
        let speed = 0.5 + 0.25 * k as f64;
        rock.velocity_m_s = DVec3::new(speed, 0.1 * speed, 0.0);
        rock.angular_velocity_rad_s = DVec3::new(0.0, 20.0 * k as f64, 50.0);
        bodies.push(rock);
        // A face x = o.x towards the rock, the rock's centre line 4 mm inside its corner.
        let o = DVec3::new(0.00015 + r, y - 0.004, z - 0.004);
        let corners = [
            o,
            o + DVec3::new(0.0, 0.012, 0.0),
            o + DVec3::new(0.0, 0.0, 0.012),
            o + DVec3::new(0.012, 0.0, 0.0),
        ];
        let mut tet = BodyInit::tetrahedron(corners, r, 2700.0)?;
        tet.velocity_m_s = DVec3::new(-speed, 0.0, -0.2 * speed);
        tet.angular_velocity_rad_s = DVec3::new(-30.0, 0.0, 10.0 * k as f64);
        bodies.push(tet);
    }
    stable(bench_config(1e-7), &[], &bodies)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Backend;

    /// The rock bed at the paper's 140 rocks of 123 elements has the full-feed chamber's
    /// 17,220 elements within the mesher's ±10 % in 140 bonded fragments (no bond across
    /// rocks), its rocks start apart (no contact after two steps) but near (element pairs
    /// across rocks are candidates, so the narrow phase runs).
    #[test]
    fn the_rock_bed_has_the_paper_chamber_elements() {
        let mut w = rock_bed(PAPER_CHAMBER_ROCKS, 123).unwrap();
        let n = w.bodies().len();
        assert!(
            (n as f64 - 17_220.0).abs() <= 0.1 * 17_220.0,
            "{n} elements"
        );
        let mut fragments = w.fragment_ids().unwrap();
        fragments.sort_unstable();
        fragments.dedup();
        assert_eq!(fragments.len(), PAPER_CHAMBER_ROCKS);
        let mut cpu = crate::CpuBackend::new(0).unwrap();
        cpu.advance(&mut w, 2).unwrap();
        assert_eq!(w.contact_counts(), (0, 0));
        let candidates = w.state().pairs.pairs.len();
        assert!(candidates > n, "{candidates} candidate pairs");
    }
}
