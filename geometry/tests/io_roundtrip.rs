//! File round trips and bad-input errors.

use std::path::PathBuf;

use krossa_geometry::{
    GeometryError, MeshOptions, MshMesh, MshVersion, RockShape, TriMesh, convex_hull,
    face_adjacency, generate_rock, mesh_convex, read_msh, read_surface, stl_bytes, write_msh,
    write_stl, write_vtu,
};

fn dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("krossa-geometry-io-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn boundary(mesh: &krossa_geometry::TetMesh) -> Vec<[u32; 3]> {
    face_adjacency(mesh)
        .unwrap()
        .boundary
        .iter()
        .map(|f| f.nodes)
        .collect()
}

/// Rock → binary STL → read → hull → mesh → MSH (2.2 and 4.1) → read back: same nodes
/// (MSH prints 17 significant digits, so bit-exact), same tetrahedra, same triangles;
/// the STL is f32, so the re-read hull volume matches to f32 round-off (1e-6 relative).
#[test]
fn stl_hull_msh_round_trip() {
    let d = dir();
    let rock = generate_rock(&RockShape::default(), 5).unwrap();
    let stl = d.join("rock.stl");
    write_stl(&stl, &rock.to_trimesh()).unwrap();
    let surface = read_surface(&stl).unwrap();
    assert_eq!(surface.triangles.len(), rock.faces.len());
    let hull = convex_hull(&surface.vertices, "rock.stl").unwrap();
    let v0 = rock.mass_properties().unwrap().volume_m3;
    let v1 = hull.mass_properties().unwrap().volume_m3;
    assert!((v1 / v0 - 1.0).abs() < 1e-6, "{v0} {v1}");
    let (mesh, q) = mesh_convex(&hull, &MeshOptions::default()).unwrap();
    assert!(q.relative_volume_error < 1e-9);
    let msh = MshMesh {
        triangles: boundary(&mesh),
        tet_mesh: mesh.clone(),
    };
    for (v, name) in [(MshVersion::V2_2, "r22.msh"), (MshVersion::V4_1, "r41.msh")] {
        let p = d.join(name);
        write_msh(&p, &msh, v).unwrap();
        let back = read_msh(&p).unwrap();
        assert_eq!(back, msh, "{name}");
    }
    write_vtu(
        &d.join("rock.vtu"),
        &mesh,
        &[(
            "volume_m3",
            (0..mesh.tets.len()).map(|t| mesh.tet_volume(t)).collect(),
        )],
    )
    .unwrap();
    let vtu = std::fs::read_to_string(d.join("rock.vtu")).unwrap();
    assert!(vtu.contains(&format!("NumberOfCells=\"{}\"", mesh.tets.len())));
    assert!(write_vtu(&d.join("bad.vtu"), &mesh, &[("x", vec![1.0])]).is_err());
}

/// ASCII STL, OBJ (with a quad and v/t/n indices), ASCII and binary PLY of the same cube
/// give the same hull volume 1 (exact).
#[test]
fn ascii_formats_read() {
    let d = dir();
    let v = [
        [0., 0., 0.],
        [1., 0., 0.],
        [1., 1., 0.],
        [0., 1., 0.],
        [0., 0., 1.],
        [1., 0., 1.],
        [1., 1., 1.],
        [0., 1., 1.],
    ];
    let quads = [
        [0, 3, 2, 1],
        [4, 5, 6, 7],
        [0, 1, 5, 4],
        [2, 3, 7, 6],
        [1, 2, 6, 5],
        [0, 4, 7, 3],
    ];
    let mut obj = String::from("# cube\n");
    for p in v {
        obj += &format!("v {} {} {}\n", p[0], p[1], p[2]);
    }
    for q in quads {
        obj += &format!(
            "f {}/1/1 {} {} {}\n",
            q[0] + 1,
            q[1] + 1,
            q[2] + 1,
            q[3] + 1
        );
    }
    std::fs::write(d.join("c.obj"), &obj).unwrap();
    let mut stl = String::from("solid cube\n");
    let mut tris = Vec::new();
    for q in quads {
        tris.push([q[0], q[1], q[2]]);
        tris.push([q[0], q[2], q[3]]);
    }
    for t in &tris {
        stl += " facet normal 0 0 0\n  outer loop\n";
        for &i in t {
            let p: [f64; 3] = v[i];
            stl += &format!("   vertex {} {} {}\n", p[0], p[1], p[2]);
        }
        stl += "  endloop\n endfacet\n";
    }
    stl += "endsolid cube\n";
    std::fs::write(d.join("c.stl"), &stl).unwrap();
    let mut ply = format!(
        "ply\nformat ascii 1.0\nelement vertex 8\nproperty float x\nproperty float y\nproperty float z\nelement face {}\nproperty list uchar int vertex_indices\nend_header\n",
        quads.len()
    );
    for p in v {
        ply += &format!("{} {} {}\n", p[0], p[1], p[2]);
    }
    for q in quads {
        ply += &format!("4 {} {} {} {}\n", q[0], q[1], q[2], q[3]);
    }
    std::fs::write(d.join("c.ply"), &ply).unwrap();
    let mut bply = b"ply\nformat binary_little_endian 1.0\ncomment points only\nelement vertex 8\nproperty double x\nproperty double y\nproperty double z\nproperty uchar red\nend_header\n".to_vec();
    for p in v {
        for x in p {
            bply.extend_from_slice(&f64::to_le_bytes(x));
        }
        bply.push(200);
    }
    std::fs::write(d.join("cloud.ply"), &bply).unwrap();
    for name in ["c.obj", "c.stl", "c.ply", "cloud.ply"] {
        let m = read_surface(&d.join(name)).unwrap();
        assert_eq!(m.vertices.len(), 8, "{name}");
        let expect_tris = if name == "cloud.ply" { 0 } else { 12 };
        assert_eq!(m.triangles.len(), expect_tris, "{name}");
        if expect_tris > 0 {
            let mp =
                krossa_geometry::polyhedron_mass_properties(&m.vertices, &m.triangles).unwrap();
            assert!((mp.volume_m3 - 1.0).abs() < 1e-15, "{name}");
        }
        let h = convex_hull(&m.vertices, name).unwrap();
        assert!((h.mass_properties().unwrap().volume_m3 - 1.0).abs() < 1e-15);
    }
}

fn err_of(name: &str, bytes: &[u8]) -> String {
    let p = dir().join(name);
    std::fs::write(&p, bytes).unwrap();
    let e = match name.rsplit('.').next() {
        Some("msh") => read_msh(&p).map(|_| ()).unwrap_err(),
        _ => read_surface(&p).map(|_| ()).unwrap_err(),
    };
    let s = e.to_string();
    assert!(s.contains(name), "error does not name the file: {s}");
    s
}

/// Bad files: each error names the file, the place and what was expected.
#[test]
fn bad_inputs_are_explained() {
    assert!(err_of("empty.stl", b"").contains("empty file"));
    let mut b = stl_bytes(&TriMesh {
        vertices: vec![[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
        triangles: vec![[0, 1, 2], [0, 2, 1]],
    });
    b.truncate(84 + 50 + 20);
    let e = err_of("truncated.stl", &b);
    assert!(
        e.contains("byte offset 134") && e.contains("2 triangles"),
        "{e}"
    );
    let e = err_of("nan.obj", b"v 0 0 0\nv 1 0 0\nv nan 1 0\n");
    assert!(e.contains("line 3") && e.contains("finite"), "{e}");
    let e = err_of("badidx.obj", b"v 0 0 0\nf 1 2 3\n");
    assert!(e.contains("line 2") && e.contains("vertex index"), "{e}");
    let e = err_of("v3.msh", b"$MeshFormat\n3.0 0 8\n$EndMeshFormat\n");
    assert!(e.contains("line 2") && e.contains("2.2 or 4.1"), "{e}");
    let e = err_of("bin.msh", b"$MeshFormat\n4.1 1 8\n$EndMeshFormat\n");
    assert!(e.contains("ASCII"), "{e}");
    let e = err_of(
        "short.msh",
        b"$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n3\n1 0 0 0\n",
    );
    assert!(e.contains("line 7") && e.contains("end of file"), "{e}");
    let e = err_of("badtag.msh", b"$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n1\n1 0 0 0\n$EndNodes\n$Elements\n1\n1 4 2 1 1 1 2 3 4\n$EndElements\n");
    assert!(e.contains("line 10") && e.contains("node tag"), "{e}");
    let e = err_of("trunc.ply", b"ply\nformat binary_little_endian 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\nend_header\n\0\0\0\0");
    assert!(e.contains("byte offset") && e.contains("vertex"), "{e}");
    let e = err_of("x.xyz", b"1 2 3");
    assert!(e.contains("unsupported"), "{e}");
    // Fewer than 4 non-coplanar points in a valid file.
    let p = dir().join("flat.obj");
    std::fs::write(&p, b"v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\n").unwrap();
    let m = read_surface(&p).unwrap();
    let e = convex_hull(&m.vertices, &p.display().to_string()).unwrap_err();
    assert!(matches!(e, GeometryError::Degenerate { .. }));
    assert!(e.to_string().contains("flat.obj") && e.to_string().contains("coplanar"));
}
