//! VTU frames read back by an independent reader: VTK's own XML reader (the Python `vtk`
//! package, the library ParaView reads with), run by `read_vtu.py` through the
//! interpreter named by `KROSSA_PYTHON` (`.ci/run` installs it in a venv). Without it the
//! tests skip with a message, except under `CI`, where they fail.
//!
//! Why VTK and not meshio: meshio 5.3 refuses a file that mixes polyhedra with other cells,
//! and a crusher frame holds both (rigid rocks and tetrahedral elements).
//!
//! Each test writes a frame in both encodings, reads both back, and compares points (bit
//! for bit), cells (types, point ids, polyhedron faces) and every cell field (ints exactly,
//! floats bit for bit) with the world it came from.

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use glam::{DQuat, DVec3};
use krossa_dem::{BodyInit, DemConfig, ShapeKind, VtuEncoding, World, bodies_vtu, rock_body};
use krossa_fracture::{BondMaterial, SpringLaw};
use krossa_geometry::TetMesh;
use krossa_validation::{disc_mesh, run_brazilian};
use serde::Deserialize;

const R_D: f64 = 0.5e-3;
const RHO: f64 = 2700.0;
const VTK_TETRA: u8 = 10;
const VTK_POLYHEDRON: u8 = 42;

/// The interpreter with the `vtk` package, or `None` (skip) outside CI.
fn python() -> Option<PathBuf> {
    match std::env::var_os("KROSSA_PYTHON") {
        Some(p) => Some(PathBuf::from(p)),
        None if std::env::var_os("CI").is_some() => {
            panic!("CI is set but KROSSA_PYTHON is not: .ci/run must install the VTK reader")
        }
        None => {
            eprintln!(
                "skipped: set KROSSA_PYTHON to a Python with the `vtk` package \
                 (see .ci/run) to read the VTU frames back"
            );
            None
        }
    }
}

/// One cell-data array as VTK read it.
#[derive(Debug, Deserialize, PartialEq)]
struct Field {
    #[serde(default)]
    float_bits: Option<Vec<u64>>,
    #[serde(default)]
    ints: Option<Vec<i64>>,
    components: usize,
    vtk_type: String,
}

/// What VTK read from one file.
#[derive(Debug, Deserialize, PartialEq)]
struct Readback {
    points: Vec<u64>,
    types: Vec<u8>,
    cells: Vec<Vec<i64>>,
    faces: Vec<Vec<Vec<i64>>>,
    cell_data: BTreeMap<String, Field>,
}

impl Readback {
    fn floats(&self, name: &str) -> &[u64] {
        self.cell_data[name].float_bits.as_deref().unwrap()
    }
    fn ints(&self, name: &str) -> &[i64] {
        self.cell_data[name].ints.as_deref().unwrap()
    }
}

/// Writes each `(name, bytes)` into a fresh directory and reads them all back with VTK.
fn read_back(py: &Path, tag: &str, files: &[(&str, &[u8])]) -> Vec<Readback> {
    let dir = std::env::temp_dir().join(format!("krossa-vtu-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let paths: Vec<PathBuf> = files
        .iter()
        .map(|(name, bytes)| {
            let p = dir.join(name);
            std::fs::write(&p, bytes).unwrap();
            p
        })
        .collect();
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/read_vtu.py");
    let out = Command::new(py)
        .arg(&script)
        .args(&paths)
        .output()
        .unwrap_or_else(|e| panic!("cannot run {}: {e}", py.display()));
    std::fs::remove_dir_all(&dir).unwrap();
    assert!(
        out.status.success(),
        "read_vtu.py failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    let backs: Vec<Readback> = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(backs.len(), files.len());
    backs
}

fn bits(v: impl IntoIterator<Item = DVec3>) -> Vec<u64> {
    v.into_iter()
        .flat_map(|p| p.to_array().map(f64::to_bits))
        .collect()
}

/// Compares a readback with the world it was written from: points are the active bodies'
/// core vertices at their poses, body after body; a tetrahedral core is a `VTK_TETRA` over
/// its four points with positive orientation (VTK's: (0, 1, 2) faces the fourth); any
/// other core a `VTK_POLYHEDRON` with the core's faces; fields equal the world's.
fn check_against_world(r: &Readback, world: &World) {
    let b = world.bodies();
    let active: Vec<usize> = (0..b.len()).filter(|&i| b.active[i]).collect();
    let mut points = Vec::new();
    for &i in &active {
        let shape = &b.shapes[b.shape[i] as usize];
        points.extend(
            shape
                .vertices()
                .iter()
                .map(|v| b.position[i] + b.rotation[i] * *v),
        );
    }
    assert_eq!(r.points, bits(points.iter().copied()), "points");
    assert_eq!(r.types.len(), active.len());
    let mut base = 0i64;
    for (c, &i) in active.iter().enumerate() {
        let shape = &b.shapes[b.shape[i] as usize];
        let n = shape.vertices().len() as i64;
        let cell = &r.cells[c];
        if n == 4 {
            assert_eq!(r.types[c], VTK_TETRA, "cell {c}");
            let mut sorted = cell.clone();
            sorted.sort();
            assert_eq!(sorted, (base..base + 4).collect::<Vec<_>>(), "cell {c}");
            let p: [DVec3; 4] = [0, 1, 2, 3].map(|k| points[cell[k] as usize]);
            let volume = (p[1] - p[0]).cross(p[2] - p[0]).dot(p[3] - p[0]);
            assert!(
                volume > 0.0,
                "cell {c}: VTK orientation, got volume {volume:e}"
            );
            assert!(r.faces[c].is_empty());
        } else {
            assert_eq!(r.types[c], VTK_POLYHEDRON, "cell {c}");
            assert_eq!(*cell, (base..base + n).collect::<Vec<_>>(), "cell {c}");
            let faces: Vec<Vec<i64>> = (0..shape.faces().len())
                .map(|f| {
                    shape
                        .face_vertices(f)
                        .iter()
                        .map(|&v| base + v as i64)
                        .collect()
                })
                .collect();
            assert_eq!(r.faces[c], faces, "cell {c} faces");
        }
        base += n;
    }
    let velocity: Vec<DVec3> = active.iter().map(|&i| b.velocity[i]).collect();
    assert_eq!(r.floats("velocity"), bits(velocity));
    let omega: Vec<DVec3> = active.iter().map(|&i| world.angular_velocity(i)).collect();
    assert_eq!(r.floats("angular_velocity"), bits(omega));
    let pick = |all: &[u32]| -> Vec<i64> { active.iter().map(|&i| all[i] as i64).collect() };
    let body_ids: Vec<i64> = active.iter().map(|&i| i as i64).collect();
    assert_eq!(r.ints("body_id"), body_ids);
    assert_eq!(r.ints("rock_id"), pick(&world.rock_ids()));
    assert_eq!(r.ints("fragment_id"), pick(&world.fragment_ids().unwrap()));
    let damage = world.element_damage();
    let damage: Vec<u64> = active.iter().map(|&i| damage[i].to_bits()).collect();
    assert_eq!(r.floats("damage"), damage);
    for (name, components) in [
        ("velocity", 3),
        ("angular_velocity", 3),
        ("body_id", 1),
        ("rock_id", 1),
        ("fragment_id", 1),
        ("damage", 1),
    ] {
        assert_eq!(r.cell_data[name].components, components, "{name}");
    }
    assert_eq!(r.cell_data.len(), 6, "{:?}", r.cell_data.keys());
}

fn law() -> SpringLaw {
    BondMaterial::paper_table1().spring_law(R_D).unwrap()
}

fn config() -> DemConfig {
    DemConfig {
        time_step_s: 1e-8,
        gravity_m_s2: DVec3::ZERO,
        allow_unstable_time_step: true,
        ..Default::default()
    }
}

fn translated(mesh: &TetMesh, by: DVec3) -> TetMesh {
    TetMesh {
        nodes: mesh
            .nodes
            .iter()
            .map(|p| (DVec3::from_array(*p) + by).to_array())
            .collect(),
        tets: mesh.tets.clone(),
    }
}

/// Frame sizes in bytes, by encoding.
#[derive(Debug, Clone, Copy)]
struct Sizes {
    zlib: usize,
    raw: usize,
    ascii: usize,
}

/// Writes one frame in the three encodings and reads each back: each equals the world,
/// and the three readbacks are identical.
fn round_trip(py: &Path, tag: &str, world: &World) -> Sizes {
    let zlib = bodies_vtu(world, VtuEncoding::Zlib).unwrap();
    let raw = bodies_vtu(world, VtuEncoding::Raw).unwrap();
    let ascii = bodies_vtu(world, VtuEncoding::Ascii).unwrap();
    assert_eq!(VtuEncoding::default(), VtuEncoding::Zlib);
    let has = |bytes: &[u8], what: &str| bytes.windows(what.len()).any(|w| w == what.as_bytes());
    assert!(has(&zlib, "vtkZLibDataCompressor") && has(&zlib, "<AppendedData encoding=\"raw\">"));
    assert!(!has(&raw, "compressor") && has(&raw, "<AppendedData encoding=\"raw\">"));
    assert!(!has(&ascii, "AppendedData") && has(&ascii, "format=\"ascii\""));
    let backs = read_back(
        py,
        tag,
        &[
            ("zlib.vtu", &zlib),
            ("raw.vtu", &raw),
            ("ascii.vtu", &ascii),
        ],
    );
    check_against_world(&backs[0], world);
    assert_eq!(backs[0], backs[1], "zlib and raw read back differently");
    assert_eq!(backs[0], backs[2], "zlib and ASCII read back differently");
    Sizes {
        zlib: zlib.len(),
        raw: raw.len(),
        ascii: ascii.len(),
    }
}

/// A mixed scene: a rigid icosahedron (a polyhedron cell), a second one broken into an
/// 18-element disc by the breakable trigger (the elements keep the rigid body's id as
/// their `rock_id`; the broken body itself is inactive and not written), a bonded rock
/// added as elements (`rock_id` = its first element), and a loose tetrahedron (its own
/// rock and fragment). Tetrahedra and polyhedra read back in one file.
#[test]
fn mixed_scene_reads_back_with_rock_and_fragment_ids() {
    let Some(py) = python() else { return };
    let q = DQuat::from_axis_angle(DVec3::new(1.0, 2.0, 3.0).normalize(), 0.7);
    let mut ico = rock_body(
        ShapeKind::Icosahedron,
        0.05,
        DVec3::new(1.0, 1.2, 0.9),
        q,
        DVec3::new(0.3, 0.0, 0.0),
        R_D,
        RHO,
    )
    .unwrap();
    ico.velocity_m_s = DVec3::new(0.5, -1.25, 2.0);
    ico.angular_velocity_rad_s = DVec3::new(3.0, -7.0, 0.1);
    let to_break = rock_body(
        ShapeKind::Icosahedron,
        0.05,
        DVec3::ONE,
        DQuat::IDENTITY,
        DVec3::new(-0.3, 0.0, 0.0),
        R_D,
        RHO,
    )
    .unwrap();
    let mut w = World::new(config(), vec![], vec![ico, to_break]).unwrap();
    let disc = disc_mesh(0.02, 0.01, 1, 1);
    let at = w.bodies().position[1];
    let mesh_body = w.to_body_frame(1, &translated(&disc, at));
    let broken = w.break_rock(1, &mesh_body, R_D, RHO, &law()).unwrap();
    assert_eq!(broken, 2..20);
    let added = w
        .add_bonded_rock(
            &translated(&disc, DVec3::new(0.0, 0.3, 0.0)),
            R_D,
            RHO,
            &law(),
            DVec3::new(0.0, 0.0, -1.5),
            DVec3::new(0.0, 20.0, 0.0),
        )
        .unwrap();
    assert_eq!(added, 20..38);
    let corners = [
        DVec3::new(0.0, 0.0, 0.3),
        DVec3::new(0.03, 0.0, 0.3),
        DVec3::new(0.0, 0.03, 0.3),
        DVec3::new(0.0, 0.0, 0.33),
    ];
    let mut loose = BodyInit::tetrahedron(corners, R_D, RHO).unwrap();
    loose.velocity_m_s = DVec3::new(1e-3, 2e-3, -3e-3);
    assert_eq!(w.add_bodies(vec![loose]).unwrap(), 38..39);

    let sizes = round_trip(&py, "mixed", &w);
    println!("mixed scene: {sizes:?}");
    let rock = w.rock_ids();
    let fragment = w.fragment_ids().unwrap();
    assert_eq!(rock[0], 0);
    assert!(rock[2..20].iter().all(|&r| r == 1), "{:?}", &rock[2..20]);
    assert!(rock[20..38].iter().all(|&r| r == 20));
    assert_eq!(rock[38], 38);
    assert_eq!(fragment[0], 0);
    assert!(fragment[2..20].iter().all(|&f| f == 2));
    assert!(fragment[20..38].iter().all(|&f| f == 20));
    assert_eq!(fragment[38], 38);
    assert_eq!(w.element_damage(), vec![0.0; 39]);
    // The checkpoint carries the rock records.
    let mut again = World::new(config(), vec![], vec![]).unwrap();
    again
        .restore_checkpoint(&w.checkpoint_bytes().unwrap())
        .unwrap();
    assert_eq!(again.rock_ids(), rock);
}

/// A 72-element Brazilian disc loaded past its peak (weak bonds, as in brazilian.rs): the
/// last frame reads back equal, shows the crack (some element at damage ≥ D_break), has as
/// many distinct `fragment_id`s as the test reports fragments (at least two), and every
/// pair still bonded shares a `fragment_id`.
#[test]
fn split_brazilian_disc_frame_shows_the_crack() {
    let Some(py) = python() else { return };
    let cfg = common::tiny_weak_disc();
    let mut last: Option<World> = None;
    let r = run_brazilian(&cfg, |world, _| last = Some(world.clone())).unwrap();
    let world = last.unwrap();
    round_trip(&py, "brazilian", &world);
    let fragment = world.fragment_ids().unwrap();
    let mut distinct = fragment.clone();
    distinct.sort();
    distinct.dedup();
    assert_eq!(distinct.len(), r.fragments);
    assert!(r.fragments >= 2);
    let bonds = world.bonds().unwrap();
    for (a, b) in bonds.bonded_pairs() {
        assert_eq!(fragment[a as usize], fragment[b as usize], "bonded {a}-{b}");
    }
    let d_break = bonds.law().d_break;
    let damage = world.element_damage();
    assert!(
        damage.iter().any(|&d| d >= d_break),
        "no crack in {damage:?}"
    );
    assert!(damage.iter().all(|&d| (0.0..=1.0).contains(&d)));
}

/// The 2646-element Brazilian disc (D 50 mm, t 25 mm, rings 7, layers 3), bonded, at rest
/// (a frame before the platens touch it) and in a rigid motion (v, ω ≠ 0, as in a frame
/// of a running test): all encodings read back equal to the world, and the default
/// (zlib) frame is at least 2× smaller than the ASCII one in both states.
#[test]
fn disc_frame_binary_is_half_the_size_of_ascii() {
    let Some(py) = python() else { return };
    let mut w = World::new(config(), vec![], vec![]).unwrap();
    let disc = disc_mesh(0.025, 0.025, 7, 3);
    let range = w
        .add_bonded_rock(&disc, R_D, RHO, &law(), DVec3::ZERO, DVec3::ZERO)
        .unwrap();
    assert_eq!(range.len(), 2646);
    let at_rest = round_trip(&py, "disc-rest", &w);
    for i in range {
        let x = w.bodies().position[i];
        let omega = DVec3::new(0.3, -0.2, 2.5);
        w.set_velocity(i, DVec3::new(0.01, -0.05, 0.002) + omega.cross(x), omega);
    }
    let moving = round_trip(&py, "disc-moving", &w);
    for (state, s) in [("at rest", at_rest), ("moving", moving)] {
        println!(
            "2646-element disc frame {state}: zlib {} B, raw {} B, ASCII {} B \
             (ASCII / zlib {:.2}, ASCII / raw {:.2})",
            s.zlib,
            s.raw,
            s.ascii,
            s.ascii as f64 / s.zlib as f64,
            s.ascii as f64 / s.raw as f64
        );
        assert!(2 * s.zlib <= s.ascii, "{state}: {s:?}");
        assert!(s.zlib < s.raw && s.raw < s.ascii, "{state}: {s:?}");
    }
}
