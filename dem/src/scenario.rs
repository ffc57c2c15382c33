//! Scenario description (serde/TOML): settings, walls (box, drum, plane; each with an
//! optional Archard `wear_coefficient_per_pa`, validated finite and ≥ 0), feeds of rocks
//! inserted on a lattice without overlap, output rates. Until the geometry crate's rock
//! generator lands, rocks are randomly stretched and rotated tetrahedra, boxes,
//! octahedra or icosahedra (affine images of convex solids stay convex and planar).

use std::f64::consts::TAU;

use glam::{DQuat, DVec3};
use krossa_contact::WallMesh;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::wall::check_wear_coefficient;
use crate::{BodyInit, DemConfig, DemError, Wall, WallMotion, World};

/// A whole scenario.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Simulated time (s).
    pub duration_s: f64,
    /// Worker threads (0: all cores).
    #[serde(default)]
    pub threads: usize,
    /// Seed of every random choice.
    #[serde(default)]
    pub seed: u64,
    /// Rock density (kg/m³).
    #[serde(default = "default_density")]
    pub density_kg_m3: f64,
    /// Dilation radius of the rocks (m).
    pub dilation_radius_m: f64,
    /// Engine settings.
    #[serde(default)]
    pub dem: DemConfig,
    /// Output rates.
    #[serde(default)]
    pub output: OutputSpec,
    /// Walls.
    #[serde(default)]
    pub walls: Vec<WallSpec>,
    /// Rock feeds (all inserted at t = 0).
    #[serde(default)]
    pub feed: Vec<FeedSpec>,
}

fn default_density() -> f64 {
    2700.0
}

/// Output rates.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OutputSpec {
    /// Interval between VTK frames (s).
    pub vtk_interval_s: f64,
    /// Wall load sampling rate f_s (Hz); each sample averages its interval.
    pub sample_rate_hz: f64,
    /// Interval between checkpoints (s); none if absent.
    pub checkpoint_interval_s: Option<f64>,
}

impl Default for OutputSpec {
    fn default() -> Self {
        Self {
            vtk_interval_s: 0.01,
            sample_rate_hz: 500.0,
            checkpoint_interval_s: None,
        }
    }
}

fn default_name() -> String {
    "wall".into()
}

/// A wall of a built-in kind.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum WallSpec {
    /// An axis-aligned box (inside faces), optionally without a lid.
    Box {
        /// Name.
        #[serde(default = "default_name")]
        name: String,
        /// Lower corner (m).
        min_m: DVec3,
        /// Upper corner (m).
        max_m: DVec3,
        /// Leave out the top face.
        #[serde(default)]
        open_top: bool,
        /// Archard coefficient k_w/H of the liner (1/Pa, finite, ≥ 0; default 0: wear
        /// work and peak pressure are recorded, the depth stays 0). See
        /// [`Wall::wear_coefficient_per_pa`].
        #[serde(default)]
        wear_coefficient_per_pa: f64,
        /// Motion.
        #[serde(default = "fixed")]
        motion: WallMotion,
    },
    /// A closed cylinder (mantle and two end discs) about an axis through `center_m`.
    Drum {
        /// Name.
        #[serde(default = "default_name")]
        name: String,
        /// Centre (m).
        center_m: DVec3,
        /// Axis direction.
        axis: DVec3,
        /// Inner radius (m).
        radius_m: f64,
        /// Length along the axis (m).
        length_m: f64,
        /// Facets round the circumference.
        #[serde(default = "default_segments")]
        segments: u32,
        /// Archard coefficient k_w/H of the liner (1/Pa, finite, ≥ 0; default 0: wear
        /// work and peak pressure are recorded, the depth stays 0). See
        /// [`Wall::wear_coefficient_per_pa`].
        #[serde(default)]
        wear_coefficient_per_pa: f64,
        /// Motion (e.g. rotation about the axis).
        #[serde(default = "fixed")]
        motion: WallMotion,
    },
    /// A square plate.
    Plane {
        /// Name.
        #[serde(default = "default_name")]
        name: String,
        /// Centre (m).
        center_m: DVec3,
        /// Normal.
        normal: DVec3,
        /// Half side (m).
        half_size_m: f64,
        /// Archard coefficient k_w/H of the liner (1/Pa, finite, ≥ 0; default 0: wear
        /// work and peak pressure are recorded, the depth stays 0). See
        /// [`Wall::wear_coefficient_per_pa`].
        #[serde(default)]
        wear_coefficient_per_pa: f64,
        /// Motion.
        #[serde(default = "fixed")]
        motion: WallMotion,
    },
}

fn fixed() -> WallMotion {
    WallMotion::Fixed
}
fn default_segments() -> u32 {
    48
}

/// A generated rock shape.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ShapeKind {
    /// A tetrahedral element (core shrunk by r; mass of the full tetrahedron).
    Tetrahedron,
    /// A box (6 faces).
    Box,
    /// An octahedron (8 faces).
    Octahedron,
    /// An icosahedron (20 faces).
    Icosahedron,
    /// A crushed-aggregate rock from `krossa_geometry::generate_rock` (default
    /// `RockShape`: L : I : S ≈ 1.35 : 1 : 0.8, one seed per rock drawn from the
    /// scenario seed), scaled so that its circumscribed diameter about the centroid is
    /// `size_m`; it is not stretched.
    Generated,
}

/// Rocks inserted on a lattice inside a region, randomly stretched and rotated.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FeedSpec {
    /// Shape.
    pub shape: ShapeKind,
    /// Number of rocks.
    pub count: usize,
    /// Size: the diameter of the circumscribed sphere before stretching (m).
    pub size_m: f64,
    /// Largest stretch factor along each axis (≥ 1); each axis is stretched by a random
    /// factor in [1, stretch_max], then the rock is rescaled to `size_m`.
    #[serde(default = "default_stretch")]
    pub stretch_max: f64,
    /// Lower corner of the insertion region (m).
    pub region_min_m: DVec3,
    /// Upper corner (m).
    pub region_max_m: DVec3,
    /// Initial velocity (m/s).
    #[serde(default)]
    pub velocity_m_s: DVec3,
}

fn default_stretch() -> f64 {
    1.4
}

impl Scenario {
    /// Parses a TOML scenario.
    ///
    /// # Errors
    /// [`DemError::Scenario`] with the parser's message (line and column).
    pub fn from_toml(text: &str) -> Result<Self, DemError> {
        let s: Self = toml::from_str(text).map_err(|e| DemError::Scenario(e.to_string()))?;
        for w in &s.walls {
            check_wear_coefficient(w.name(), w.wear_coefficient_per_pa())
                .map_err(DemError::Scenario)?;
        }
        Ok(s)
    }

    /// A stable identity of the scenario's content: FNV-1a 64 ([`crate::fnv1a64`]) of its
    /// canonical JSON (every key, defaults filled in, in declaration order; floats in
    /// shortest round-trip form), so comments, key order and formatting of the TOML do not
    /// matter. `threads` and `duration_s` are left out: a run may be resumed on another
    /// thread count (results are bit-identical) or extended to a longer end time.
    pub fn content_hash(&self) -> u64 {
        let canonical = Self {
            threads: 0,
            duration_s: 0.0,
            ..self.clone()
        };
        // Serialising plain data to a Vec cannot fail (no maps with non-string keys).
        let text = serde_json::to_vec(&canonical).unwrap_or_default();
        crate::fnv1a64(&text)
    }
}

fn box_mesh(lo: DVec3, hi: DVec3, open_top: bool) -> Result<WallMesh, DemError> {
    let v: Vec<DVec3> = (0..8)
        .map(|i| {
            DVec3::new(
                if i & 1 == 0 { lo.x } else { hi.x },
                if i & 2 == 0 { lo.y } else { hi.y },
                if i & 4 == 0 { lo.z } else { hi.z },
            )
        })
        .collect();
    let mut quads = vec![
        [0, 1, 3, 2],
        [0, 4, 5, 1],
        [2, 3, 7, 6],
        [0, 2, 6, 4],
        [1, 5, 7, 3],
    ];
    if !open_top {
        quads.push([4, 6, 7, 5]);
    }
    let tris = quads
        .iter()
        .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
        .collect();
    Ok(WallMesh::new(v, tris)?)
}

fn drum_mesh(
    c: DVec3,
    axis: DVec3,
    radius: f64,
    length: f64,
    n: u32,
) -> Result<WallMesh, DemError> {
    let a = axis.normalize_or(DVec3::Z);
    let (u, w) = a.any_orthonormal_pair();
    let n = n.max(3);
    let mut v = Vec::new();
    for end in [-0.5, 0.5] {
        for k in 0..n {
            let phi = TAU * k as f64 / n as f64;
            v.push(c + a * (end * length) + (u * phi.cos() + w * phi.sin()) * radius);
        }
    }
    v.push(c - a * (0.5 * length));
    v.push(c + a * (0.5 * length));
    let (c0, c1) = (2 * n, 2 * n + 1);
    let mut tris = Vec::new();
    for k in 0..n {
        let k1 = (k + 1) % n;
        tris.push([k, k1, n + k1]);
        tris.push([k, n + k1, n + k]);
        tris.push([c0, k1, k]);
        tris.push([c1, n + k, n + k1]);
    }
    Ok(WallMesh::new(v, tris)?)
}

fn plane_mesh(c: DVec3, normal: DVec3, half: f64) -> Result<WallMesh, DemError> {
    let n = normal.normalize_or(DVec3::Z);
    let (u, w) = n.any_orthonormal_pair();
    let v = vec![
        c + (-u - w) * half,
        c + (u - w) * half,
        c + (u + w) * half,
        c + (-u + w) * half,
    ];
    Ok(WallMesh::new(v, vec![[0, 1, 2], [0, 2, 3]])?)
}

impl WallSpec {
    /// The wall this spec describes; the reference point is the motion's pivot (or the
    /// wall centre for fixed and translating walls).
    ///
    /// # Errors
    /// Invalid mesh parameters.
    pub fn build(&self) -> Result<Wall, DemError> {
        let (name, mesh, motion, centre) = match self {
            WallSpec::Box {
                name,
                min_m,
                max_m,
                open_top,
                motion,
                ..
            } => (
                name,
                box_mesh(*min_m, *max_m, *open_top)?,
                motion,
                (*min_m + *max_m) * 0.5,
            ),
            WallSpec::Drum {
                name,
                center_m,
                axis,
                radius_m,
                length_m,
                segments,
                motion,
                ..
            } => (
                name,
                drum_mesh(*center_m, *axis, *radius_m, *length_m, *segments)?,
                motion,
                *center_m,
            ),
            WallSpec::Plane {
                name,
                center_m,
                normal,
                half_size_m,
                motion,
                ..
            } => (
                name,
                plane_mesh(*center_m, *normal, *half_size_m)?,
                motion,
                *center_m,
            ),
        };
        let reference_point_m = match motion {
            WallMotion::Rotation { axis_point_m, .. } => *axis_point_m,
            WallMotion::Precession { pivot_m, .. } => *pivot_m,
            _ => centre,
        };
        Ok(Wall {
            name: name.clone(),
            mesh,
            dilation_radius_m: 0.0,
            motion: *motion,
            reference_point_m,
            wear_coefficient_per_pa: self.wear_coefficient_per_pa(),
        })
    }

    /// The wall's name.
    pub fn name(&self) -> &str {
        match self {
            WallSpec::Box { name, .. }
            | WallSpec::Drum { name, .. }
            | WallSpec::Plane { name, .. } => name,
        }
    }

    /// The Archard coefficient k_w/H (1/Pa) of the wall.
    pub fn wear_coefficient_per_pa(&self) -> f64 {
        match self {
            WallSpec::Box {
                wear_coefficient_per_pa,
                ..
            }
            | WallSpec::Drum {
                wear_coefficient_per_pa,
                ..
            }
            | WallSpec::Plane {
                wear_coefficient_per_pa,
                ..
            } => *wear_coefficient_per_pa,
        }
    }
}

/// Unit-circumradius template of a shape: vertices and outward triangles.
fn template(kind: ShapeKind) -> (Vec<DVec3>, Vec<[u32; 3]>) {
    let orient = |v: &[DVec3], t: [u32; 3]| {
        let [a, b, c] = t.map(|i| v[i as usize]);
        if (b - a).cross(c - a).dot(a + b + c) < 0.0 {
            [t[0], t[2], t[1]]
        } else {
            t
        }
    };
    // Brute-force faces of a small point set with no four coplanar points.
    let faces_of = |v: &[DVec3]| {
        let n = v.len() as u32;
        let mut tris = Vec::new();
        for i in 0..n {
            for j in i + 1..n {
                for k in j + 1..n {
                    let [a, b, c] = [i, j, k].map(|x| v[x as usize]);
                    let nn = (b - a).cross(c - a);
                    let side = v.iter().map(|p| nn.dot(*p - a)).collect::<Vec<_>>();
                    let tol = 1e-9;
                    if side.iter().all(|s| *s <= tol) || side.iter().all(|s| *s >= -tol) {
                        tris.push(orient(v, [i, j, k]));
                    }
                }
            }
        }
        tris
    };
    match kind {
        ShapeKind::Generated => (Vec::new(), Vec::new()),
        ShapeKind::Tetrahedron => {
            let s = 1.0 / 3f64.sqrt();
            let v = vec![
                DVec3::new(s, s, s),
                DVec3::new(s, -s, -s),
                DVec3::new(-s, s, -s),
                DVec3::new(-s, -s, s),
            ];
            let t = faces_of(&v);
            (v, t)
        }
        ShapeKind::Box => {
            let s = 1.0 / 3f64.sqrt();
            let v: Vec<DVec3> = (0..8)
                .map(|i| {
                    DVec3::new(
                        if i & 1 == 0 { -s } else { s },
                        if i & 2 == 0 { -s } else { s },
                        if i & 4 == 0 { -s } else { s },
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
            let t = quads
                .iter()
                .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
                .map(|t| orient(&v, t))
                .collect();
            (v, t)
        }
        ShapeKind::Octahedron => {
            let v = vec![
                DVec3::X,
                -DVec3::X,
                DVec3::Y,
                -DVec3::Y,
                DVec3::Z,
                -DVec3::Z,
            ];
            let t = faces_of(&v);
            (v, t)
        }
        ShapeKind::Icosahedron => {
            let phi = 0.5 * (1.0 + 5f64.sqrt());
            let mut v = Vec::new();
            for a in [-1.0, 1.0] {
                for b in [-phi, phi] {
                    v.push(DVec3::new(0.0, a, b));
                    v.push(DVec3::new(a, b, 0.0));
                    v.push(DVec3::new(b, 0.0, a));
                }
            }
            let r = v[0].length();
            let v: Vec<DVec3> = v.into_iter().map(|p| p / r).collect();
            let t = faces_of(&v);
            (v, t)
        }
    }
}

/// One generated rock of circumscribed diameter `size_m` (before stretching) centred at
/// `center_m`.
///
/// # Errors
/// Geometry errors (e.g. a tetrahedral element too thin for the dilation).
pub fn rock_body(
    kind: ShapeKind,
    size_m: f64,
    stretch: DVec3,
    rotation: DQuat,
    center_m: DVec3,
    dilation_radius_m: f64,
    density_kg_m3: f64,
) -> Result<BodyInit, DemError> {
    if kind == ShapeKind::Generated {
        return Err(DemError::Scenario(
            "a generated rock needs its own seed: use generated_rock_body".into(),
        ));
    }
    let (v, t) = template(kind);
    let scale = 0.5 * size_m / stretch.max_element();
    let v: Vec<DVec3> = v
        .iter()
        .map(|p| center_m + rotation * (*p * stretch * scale))
        .collect();
    match kind {
        ShapeKind::Tetrahedron => {
            BodyInit::tetrahedron([v[0], v[1], v[2], v[3]], dilation_radius_m, density_kg_m3)
        }
        _ => BodyInit::convex_polyhedron(v, &t, dilation_radius_m, density_kg_m3),
    }
}

/// One rock from the geometry crate's crushed-aggregate generator (seed `seed`), turned
/// by `rotation`, scaled so that twice its largest vertex distance from the centroid is
/// `size_m`, centred at `center_m`.
///
/// # Errors
/// Geometry errors (generation, mass properties).
pub fn generated_rock_body(
    size_m: f64,
    seed: u64,
    rotation: DQuat,
    center_m: DVec3,
    dilation_radius_m: f64,
    density_kg_m3: f64,
) -> Result<BodyInit, DemError> {
    let rock = krossa_geometry::generate_rock(&krossa_geometry::RockShape::default(), seed)?;
    let pts: Vec<DVec3> = rock
        .vertices
        .iter()
        .map(|p| DVec3::from_array(*p))
        .collect();
    let centroid = pts.iter().copied().sum::<DVec3>() / pts.len().max(1) as f64;
    let radius = pts
        .iter()
        .map(|p| (*p - centroid).length())
        .fold(0.0_f64, f64::max);
    if !(radius.is_finite() && radius > 0.0) {
        return Err(DemError::Scenario(format!(
            "generated rock (seed {seed}) is degenerate"
        )));
    }
    let scale = 0.5 * size_m / radius;
    let v = pts
        .iter()
        .map(|p| center_m + rotation * ((*p - centroid) * scale))
        .collect();
    BodyInit::convex_polyhedron(v, &rock.faces, dilation_radius_m, density_kg_m3)
}

fn random_rotation(rng: &mut ChaCha8Rng) -> DQuat {
    // Uniform random rotation (Shoemake).
    let (u1, u2, u3): (f64, f64, f64) = (rng.random(), rng.random(), rng.random());
    let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
    DQuat::from_xyzw(
        a * (TAU * u2).sin(),
        a * (TAU * u2).cos(),
        b * (TAU * u3).sin(),
        b * (TAU * u3).cos(),
    )
    .normalize()
}

/// Generates the rocks of a feed on a lattice (one rock per cell of side size + 2r +
/// 10% gap), row by row from the region's lower corner.
///
/// # Errors
/// [`DemError::Scenario`] when the region cannot hold `count` rocks.
pub fn feed_bodies(
    feed: &FeedSpec,
    dilation_radius_m: f64,
    density_kg_m3: f64,
    rng: &mut ChaCha8Rng,
) -> Result<Vec<BodyInit>, DemError> {
    let cell = 1.1 * (feed.size_m + 2.0 * dilation_radius_m);
    let ext = feed.region_max_m - feed.region_min_m;
    let n = (ext / cell).floor();
    let (nx, ny, nz) = (
        n.x.max(0.0) as usize,
        n.y.max(0.0) as usize,
        n.z.max(0.0) as usize,
    );
    if nx * ny * nz < feed.count {
        return Err(DemError::Scenario(format!(
            "feed region holds {} rocks of size {} m, {} requested",
            nx * ny * nz,
            feed.size_m,
            feed.count
        )));
    }
    if feed.stretch_max.is_nan() || feed.stretch_max < 1.0 {
        return Err(DemError::Scenario("stretch_max must be ≥ 1".into()));
    }
    let mut out = Vec::with_capacity(feed.count);
    for k in 0..feed.count {
        let (ix, iy, iz) = (k % nx, (k / nx) % ny, k / (nx * ny));
        let c = feed.region_min_m
            + DVec3::new(ix as f64 + 0.5, iy as f64 + 0.5, iz as f64 + 0.5) * cell;
        let stretch = DVec3::new(
            rng.random_range(1.0..=feed.stretch_max),
            rng.random_range(1.0..=feed.stretch_max),
            rng.random_range(1.0..=feed.stretch_max),
        );
        let q = random_rotation(rng);
        let mut b = if feed.shape == ShapeKind::Generated {
            let seed: u64 = rng.random();
            generated_rock_body(feed.size_m, seed, q, c, dilation_radius_m, density_kg_m3)?
        } else {
            rock_body(
                feed.shape,
                feed.size_m,
                stretch,
                q,
                c,
                dilation_radius_m,
                density_kg_m3,
            )?
        };
        b.velocity_m_s = feed.velocity_m_s;
        out.push(b);
    }
    Ok(out)
}

/// Builds the world of a scenario (walls, then every feed).
///
/// # Errors
/// Any invalid part of the scenario.
pub fn build_world(s: &Scenario) -> Result<World, DemError> {
    let walls = s
        .walls
        .iter()
        .map(WallSpec::build)
        .collect::<Result<Vec<_>, _>>()?;
    let mut rng = ChaCha8Rng::seed_from_u64(s.seed);
    let mut bodies = Vec::new();
    for f in &s.feed {
        bodies.extend(feed_bodies(
            f,
            s.dilation_radius_m,
            s.density_kg_m3,
            &mut rng,
        )?);
    }
    let mut world = World::new(s.dem.clone(), walls, bodies)?;
    world.set_scenario_hash(s.content_hash());
    Ok(world)
}
