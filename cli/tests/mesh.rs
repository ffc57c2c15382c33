//! End-to-end tests of `krossa mesh`: sizing by element count, MSH output with physical
//! groups, and `.msh` input (tetrahedra taken as given, `--remesh`, surface-only files).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use krossa_geometry::{MshMesh, MshVersion, read_msh, write_msh};

fn krossa(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_krossa"))
        .args(args)
        .output()
        .expect("the krossa binary runs")
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("krossa-cli-mesh-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn ok(o: &Output) -> String {
    assert!(
        o.status.success(),
        "krossa failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8(o.stdout.clone()).unwrap()
}

fn failed(o: &Output) -> String {
    assert!(!o.status.success(), "krossa should have failed");
    String::from_utf8(o.stderr.clone()).unwrap()
}

/// `--elements 123` (the README's command): the count is met within ±10 % and reported
/// with both l_e readings and the searched l_e; `rock.msh` names the groups; the count and
/// `--element-size` exclude each other; `--elements 0` is refused naming the parameter.
#[test]
fn mesh_to_an_element_count() {
    let dir = scratch("count");
    let out = dir.join("rock");
    let stdout = ok(&krossa(&[
        "mesh",
        "--generate",
        "--seed",
        "7",
        "--size-m",
        "0.1",
        "--elements",
        "123",
        "--dilation-m",
        "0.0005",
        "--out",
        s(&out),
    ]));
    assert!(stdout.contains("(requested 123)"), "{stdout}");
    let q = json(&out.join("quality.json"));
    assert_eq!(q["sizing"], "element_count");
    assert_eq!(q["requested_elements"], 123);
    let n = q["elements"].as_u64().unwrap();
    assert!((111..=135).contains(&n), "{n} elements");
    let err = q["relative_count_error"].as_f64().unwrap();
    assert!((err - (n as f64 - 123.0) / 123.0).abs() < 1e-12);
    assert!(q["target_relative_element_size"].is_null());
    let le = q["mesher_relative_element_size"].as_f64().unwrap();
    assert!(le > 0.1 && le < 0.3, "searched l_e {le}");
    let (vol, edge) = (
        q["mean_relative_element_size"].as_f64().unwrap(),
        q["mean_relative_edge_diameter"].as_f64().unwrap(),
    );
    assert!(vol > 0.1 && edge > vol, "{vol} {edge}");
    assert!(q["min_radius_ratio"].as_f64().unwrap() >= 0.1);
    let text = std::fs::read_to_string(out.join("rock.msh")).unwrap();
    assert!(text.contains("$PhysicalNames\n2\n2 1 \"surface\"\n3 2 \"rock\"\n$EndPhysicalNames"));
    assert_eq!(
        read_msh(&out.join("rock.msh")).unwrap().tet_mesh.tets.len() as u64,
        n
    );

    let both = krossa(&[
        "mesh",
        "--generate",
        "--elements",
        "123",
        "--element-size",
        "0.2",
        "--out",
        s(&dir.join("both")),
    ]);
    let e = failed(&both);
    assert!(
        e.contains("--elements") && e.contains("--element-size"),
        "{e}"
    );
    assert!(!dir.join("both").exists());

    let zero = krossa(&[
        "mesh",
        "--generate",
        "--elements",
        "0",
        "--out",
        s(&dir.join("zero")),
    ]);
    let e = failed(&zero);
    assert!(e.contains("elements = 0"), "{e}");
    assert!(!dir.join("zero").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// An `.msh` with tetrahedra (4.1 from `krossa mesh`, and the same mesh as 2.2) is taken as
/// given: same elements and nodes, sizing "given", the volume equals its convex hull's;
/// sizing flags without `--remesh` are refused (output directory untouched); `--remesh
/// --elements 60` remeshes its hull to about 60; a surface-only `.msh` is meshed like a scan.
#[test]
fn mesh_input_msh() {
    let dir = scratch("msh");
    let gen_dir = dir.join("gen");
    ok(&krossa(&[
        "mesh",
        "--generate",
        "--seed",
        "3",
        "--elements",
        "123",
        "--out",
        s(&gen_dir),
    ]));
    let msh41 = gen_dir.join("rock.msh");
    let original = read_msh(&msh41).unwrap();
    let msh22 = dir.join("rock22.msh");
    write_msh(&msh22, &original, MshVersion::V2_2).unwrap();
    for (input, name) in [(&msh41, "given41"), (&msh22, "given22")] {
        let out = dir.join(name);
        ok(&krossa(&["mesh", "--input", s(input), "--out", s(&out)]));
        let q = json(&out.join("quality.json"));
        assert_eq!(q["sizing"], "given", "{name}");
        assert_eq!(
            q["elements"].as_u64().unwrap() as usize,
            original.tet_mesh.tets.len()
        );
        assert_eq!(
            q["nodes"].as_u64().unwrap() as usize,
            original.tet_mesh.nodes.len()
        );
        assert!(
            q["relative_volume_error"].as_f64().unwrap() < 1e-9,
            "{name}"
        );
        assert_eq!(read_msh(&out.join("rock.msh")).unwrap(), original, "{name}");
    }

    let refused = dir.join("refused");
    let e = failed(&krossa(&[
        "mesh",
        "--input",
        s(&msh41),
        "--elements",
        "60",
        "--out",
        s(&refused),
    ]));
    assert!(e.contains("rock.msh") && e.contains("--remesh"), "{e}");
    assert!(!refused.exists());

    let remeshed = dir.join("remeshed");
    ok(&krossa(&[
        "mesh",
        "--input",
        s(&msh41),
        "--remesh",
        "--elements",
        "60",
        "--out",
        s(&remeshed),
    ]));
    let q = json(&remeshed.join("quality.json"));
    assert_eq!(q["sizing"], "element_count");
    let n = q["elements"].as_u64().unwrap();
    assert!((54..=66).contains(&n), "{n} elements");

    let surface = dir.join("surface.msh");
    write_msh(
        &surface,
        &MshMesh {
            tet_mesh: krossa_geometry::TetMesh {
                nodes: original.tet_mesh.nodes.clone(),
                tets: Vec::new(),
            },
            triangles: original.triangles.clone(),
        },
        MshVersion::V4_1,
    )
    .unwrap();
    let from_surface = dir.join("from_surface");
    ok(&krossa(&[
        "mesh",
        "--input",
        s(&surface),
        "--out",
        s(&from_surface),
    ]));
    let q = json(&from_surface.join("quality.json"));
    assert_eq!(q["sizing"], "relative_element_size");
    let (v0, v1) = (
        original.tet_mesh.volume(),
        q["hull_volume_m3"].as_f64().unwrap(),
    );
    assert!((v1 / v0 - 1.0).abs() < 1e-9, "{v0} {v1}");
    std::fs::remove_dir_all(&dir).unwrap();
}
