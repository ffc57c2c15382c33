//! Seeded mutation tests of every mesh reader: 2,000 mutated inputs per format (STL ASCII
//! and binary, OBJ, PLY ASCII and binary, MSH 2.2 and 4.1). No input may panic; every
//! error names the file and a line (1-based, every physical line counted) or a byte
//! offset inside the file. A surface that parses goes on through what `krossa mesh
//! --input` does next (exact hull, coarse hull, mass properties, and for the first
//! accepted cases the mesher and the dilation); a parsed MSH goes through validation and
//! the face adjacency. Those later steps must not panic either; their errors name the
//! file.

mod mutation;

use std::path::{Path, PathBuf};

use krossa_geometry::{
    GeometryError, MeshOptions, MshMesh, MshVersion, RockShape, TriMesh, coarse_hull, convex_hull,
    dilate, face_adjacency, generate_rock, mesh_convex, msh_string, read_msh, read_surface,
    stl_bytes,
};
use mutation::{Style, byte_offset, line_numbers_within, run_cases};

const CASES: u64 = 2000;

fn dir(kind: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "krossa-geometry-mutation-{}-{kind}",
        std::process::id()
    ));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn rock() -> TriMesh {
    generate_rock(&RockShape::default(), 3)
        .unwrap()
        .to_trimesh()
}

fn stl_ascii(m: &TriMesh) -> String {
    let mut s = String::from("solid rock\n");
    for t in &m.triangles {
        s += " facet normal 0 0 0\n  outer loop\n";
        for &i in t {
            let p = m.vertices[i as usize];
            s += &format!("   vertex {:e} {:e} {:e}\n", p[0], p[1], p[2]);
        }
        s += "  endloop\n endfacet\n";
    }
    s + "endsolid rock\n"
}

fn obj(m: &TriMesh) -> String {
    let mut s = String::from("# rock\no rock\n");
    for p in &m.vertices {
        s += &format!("v {:e} {:e} {:e}\n", p[0], p[1], p[2]);
    }
    s += "vn 0 0 1\n";
    for t in &m.triangles {
        s += &format!("f {}//1 {}//1 {}//1\n", t[0] + 1, t[1] + 1, t[2] + 1);
    }
    s
}

fn ply_header(m: &TriMesh, format: &str, coord: &str) -> String {
    format!(
        "ply\nformat {format} 1.0\ncomment a rock\nelement vertex {}\nproperty {coord} x\nproperty {coord} y\nproperty {coord} z\nelement face {}\nproperty list uchar int vertex_indices\nend_header\n",
        m.vertices.len(),
        m.triangles.len()
    )
}

fn ply_ascii(m: &TriMesh) -> String {
    let mut s = ply_header(m, "ascii", "double");
    for p in &m.vertices {
        s += &format!("{:e} {:e} {:e}\n", p[0], p[1], p[2]);
    }
    for t in &m.triangles {
        s += &format!("3 {} {} {}\n", t[0], t[1], t[2]);
    }
    s
}

fn ply_binary(m: &TriMesh) -> Vec<u8> {
    let mut b = ply_header(m, "binary_little_endian", "float").into_bytes();
    for p in &m.vertices {
        for x in p {
            b.extend_from_slice(&(*x as f32).to_le_bytes());
        }
    }
    for t in &m.triangles {
        b.push(3);
        for i in t {
            b.extend_from_slice(&(*i as i32).to_le_bytes());
        }
    }
    b
}

fn msh(version: MshVersion) -> String {
    let hull = convex_hull(&rock().vertices, "rock").unwrap();
    let options = MeshOptions {
        relative_element_size: 0.5,
        ..MeshOptions::default()
    };
    let (mesh, _) = mesh_convex(&hull, &options).unwrap();
    let triangles = face_adjacency(&mesh)
        .unwrap()
        .boundary
        .iter()
        .map(|f| f.nodes)
        .collect();
    msh_string(
        &MshMesh {
            tet_mesh: mesh,
            triangles,
        },
        version,
    )
}

/// The error of a reader must name the file and a line within it or a byte offset
/// within it.
fn located(e: &GeometryError, path: &Path, input: &[u8]) -> Result<bool, String> {
    let msg = e.to_string();
    if !matches!(e, GeometryError::Parse { .. }) {
        return Err(format!("not a parse error with a place: {msg}"));
    }
    match byte_offset(&msg) {
        Some(o) if o <= input.len() && msg.contains(&path.display().to_string()) => Ok(false),
        Some(o) => Err(format!(
            "byte offset {o} of a {}-byte file: {msg}",
            input.len()
        )),
        None => line_numbers_within(&msg, &path.display().to_string(), input).map(|()| false),
    }
}

/// The errors of the steps after parsing must name the file (they are about the whole
/// point set, so there is no line to name) or be about the mesher's parameters.
fn named(e: &GeometryError, name: &str) -> Result<bool, String> {
    let msg = e.to_string();
    match e {
        GeometryError::Degenerate { context, .. } if context == name => Ok(false),
        GeometryError::NotASolid { .. }
        | GeometryError::ElementTooThin { .. }
        | GeometryError::Meshing(_) => Ok(false),
        _ if msg.contains(name) => Ok(false),
        _ => Err(format!(
            "a step after parsing gives an error without the file: {msg}"
        )),
    }
}

/// Parses a surface and takes it through `krossa mesh --input`'s next steps; the
/// mesher and the dilation run for the first `full_runs` accepted cases.
fn surface_check(kind: &'static str, ext: &str, base: &[u8]) {
    let d = dir(kind);
    let path = d.join(format!("input.{ext}"));
    let name = path.display().to_string();
    let meshed = std::cell::Cell::new(0usize);
    let tally = run_cases(kind, base, style_of(kind), CASES, |input| {
        std::fs::write(&path, input).unwrap();
        let surface = match read_surface(&path) {
            Ok(s) => s,
            Err(e) => return located(&e, &path, input),
        };
        let hull = match convex_hull(&surface.vertices, &name) {
            Ok(h) => h,
            Err(e) => return named(&e, &name),
        };
        if let Err(e) = hull.mass_properties() {
            return named(&e, &name);
        }
        let coarse = match coarse_hull(&hull.vertices, 21, &name) {
            Ok(h) => h,
            Err(e) => return named(&e, &name),
        };
        if meshed.get() < 25 {
            meshed.set(meshed.get() + 1);
            let options = MeshOptions {
                relative_element_size: 0.5,
                ..MeshOptions::default()
            };
            let (mesh, _) = match mesh_convex(&coarse, &options) {
                Ok(m) => m,
                Err(e) => return named(&e, &name),
            };
            if let Err(e) = dilate(&mesh, 1e-4) {
                return named(&e, &name);
            }
        }
        Ok(true)
    });
    assert!(
        tally.accepted > 0,
        "{kind}: no mutated input parsed: {tally:?}"
    );
    std::fs::remove_dir_all(&d).unwrap();
}

fn style_of(kind: &str) -> Style {
    if kind.contains("binary") {
        Style::Binary
    } else {
        Style::Text
    }
}

fn msh_check(kind: &'static str, base: &[u8]) {
    let d = dir(kind);
    let path = d.join("input.msh");
    let tally = run_cases(kind, base, Style::Text, CASES, |input| {
        std::fs::write(&path, input).unwrap();
        let mesh = match read_msh(&path) {
            Ok(m) => m,
            Err(e) => return located(&e, &path, input),
        };
        // Every tetrahedron read is positively oriented and references nodes that exist.
        if let Err(e) = mesh.tet_mesh.validate() {
            return Err(format!("read_msh accepted an invalid mesh: {e}"));
        }
        // The adjacency may refuse a face shared by three elements; it must not panic.
        Ok(face_adjacency(&mesh.tet_mesh).is_ok())
    });
    assert!(
        tally.accepted > 0,
        "{kind}: no mutated input parsed: {tally:?}"
    );
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn stl_ascii_mutations() {
    surface_check("STL ascii", "stl", stl_ascii(&rock()).as_bytes());
}

#[test]
fn stl_binary_mutations() {
    surface_check("STL binary", "stl", &stl_bytes(&rock()));
}

#[test]
fn obj_mutations() {
    surface_check("OBJ", "obj", obj(&rock()).as_bytes());
}

#[test]
fn ply_ascii_mutations() {
    surface_check("PLY ascii", "ply", ply_ascii(&rock()).as_bytes());
}

#[test]
fn ply_binary_mutations() {
    surface_check("PLY binary", "ply", &ply_binary(&rock()));
}

#[test]
fn msh_2_2_mutations() {
    msh_check("MSH 2.2", msh(MshVersion::V2_2).as_bytes());
}

#[test]
fn msh_4_1_mutations() {
    msh_check("MSH 4.1", msh(MshVersion::V4_1).as_bytes());
}
