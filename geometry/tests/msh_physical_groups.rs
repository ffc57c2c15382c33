//! MSH output carries physical groups: a volume group "rock" with the tetrahedra and a
//! surface group "surface" with the boundary triangles, in both 2.2 and 4.1, and our own
//! reader still reads the files back exactly. The sections are checked here with a small
//! independent parse of the text (not `read_msh`, which skips them).

use krossa_geometry::{
    MeshOptions, MshMesh, MshVersion, RockShape, face_adjacency, generate_rock, mesh_convex,
    msh_string, read_msh,
};

fn rock_msh() -> MshMesh {
    let rock = generate_rock(&RockShape::default(), 8).unwrap();
    let (mesh, _) = mesh_convex(&rock, &MeshOptions::default()).unwrap();
    let triangles = face_adjacency(&mesh)
        .unwrap()
        .boundary
        .iter()
        .map(|f| f.nodes)
        .collect();
    MshMesh {
        tet_mesh: mesh,
        triangles,
    }
}

/// The lines between `$NAME` and `$EndNAME`.
fn section<'a>(text: &'a str, name: &str) -> Vec<&'a str> {
    let mut lines = text.lines();
    assert!(lines.any(|l| l == format!("${name}")), "no ${name} section");
    lines.take_while(|l| *l != format!("$End{name}")).collect()
}

fn numbers(line: &str) -> Vec<f64> {
    line.split_whitespace()
        .map(|t| t.parse().unwrap())
        .collect()
}

/// `$PhysicalNames` as (dimension, tag, name), checked to be the two groups.
fn physical_names(text: &str) -> Vec<(u32, u32, String)> {
    let names = section(text, "PhysicalNames");
    assert_eq!(names[0], "2");
    let groups: Vec<(u32, u32, String)> = names[1..]
        .iter()
        .map(|l| {
            let mut t = l.splitn(3, ' ');
            (
                t.next().unwrap().parse().unwrap(),
                t.next().unwrap().parse().unwrap(),
                t.next().unwrap().trim_matches('"').to_string(),
            )
        })
        .collect();
    assert_eq!(
        groups,
        vec![(2, 1, "surface".to_string()), (3, 2, "rock".to_string())]
    );
    groups
}

/// MSH 4.1: `$PhysicalNames` comes before `$Entities`; the surface entity carries physical
/// tag 1 ("surface"), the volume entity physical tag 2 ("rock") and is bounded by the
/// surface; the element blocks are the triangles on surface 1 and the tetrahedra on
/// volume 1; `read_msh` reads the file back exactly.
#[test]
fn msh41_has_rock_and_surface_groups() {
    let msh = rock_msh();
    let text = msh_string(&msh, MshVersion::V4_1);
    assert!(text.find("$PhysicalNames").unwrap() < text.find("$Entities").unwrap());
    physical_names(&text);
    let entities = section(&text, "Entities");
    assert_eq!(numbers(entities[0]), vec![0.0, 0.0, 1.0, 1.0]);
    // tag, 6 bbox numbers, numPhysicalTags, physicalTag, numBounding, bounding...
    let surface = numbers(entities[1]);
    assert_eq!(surface[0], 1.0);
    assert_eq!(&surface[7..], &[1.0, 1.0, 0.0]);
    let volume = numbers(entities[2]);
    assert_eq!(volume[0], 1.0);
    assert_eq!(&volume[7..], &[1.0, 2.0, 1.0, 1.0]);
    let elements = section(&text, "Elements");
    let header = numbers(elements[0]);
    let mut blocks = Vec::new();
    let mut at = 1;
    for _ in 0..header[0] as usize {
        let b = numbers(elements[at]);
        at += 1 + b[3] as usize;
        blocks.push(b);
    }
    assert_eq!(at, elements.len());
    // (entity dimension, entity tag, element type, count)
    assert_eq!(
        blocks,
        vec![
            vec![2.0, 1.0, 2.0, msh.triangles.len() as f64],
            vec![3.0, 1.0, 4.0, msh.tet_mesh.tets.len() as f64],
        ]
    );
    let dir = std::env::temp_dir().join(format!("krossa-msh-groups-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("rock41.msh");
    std::fs::write(&path, &text).unwrap();
    assert_eq!(read_msh(&path).unwrap(), msh);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// MSH 2.2: the same `$PhysicalNames`; every triangle has tags `1 1` (physical "surface",
/// elementary 1) and every tetrahedron `2 1` (physical "rock"); `read_msh` reads it back.
#[test]
fn msh22_has_rock_and_surface_groups() {
    let msh = rock_msh();
    let text = msh_string(&msh, MshVersion::V2_2);
    assert!(text.find("$PhysicalNames").unwrap() < text.find("$Nodes").unwrap());
    physical_names(&text);
    let elements = section(&text, "Elements");
    let (mut tris, mut tets) = (0, 0);
    for l in &elements[1..] {
        let v = numbers(l);
        assert_eq!(v[2], 2.0, "two tags: {l}");
        match v[1] as u32 {
            2 => {
                assert_eq!(&v[3..5], &[1.0, 1.0], "{l}");
                tris += 1;
            }
            4 => {
                assert_eq!(&v[3..5], &[2.0, 1.0], "{l}");
                tets += 1;
            }
            t => panic!("element type {t}"),
        }
    }
    assert_eq!((tris, tets), (msh.triangles.len(), msh.tet_mesh.tets.len()));
    let dir = std::env::temp_dir().join(format!("krossa-msh22-groups-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("rock22.msh");
    std::fs::write(&path, &text).unwrap();
    assert_eq!(read_msh(&path).unwrap(), msh);
    std::fs::remove_dir_all(&dir).unwrap();
}
