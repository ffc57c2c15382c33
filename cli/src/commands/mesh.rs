//! `krossa mesh`: a rock (STL/OBJ/PLY scan or generated) → convex hull → dilated,
//! bonded tetrahedral elements, written as gmsh MSH 4.1, VTK and a quality report.

use crate::output::OutDir;
use anyhow::{Context, Result, bail};
use krossa_geometry::{
    ConvexPolyhedron, MeshOptions, MshMesh, MshVersion, RockShape, coarse_hull, convex_hull,
    dilate, face_adjacency, generate_rock, mesh_convex, msh_string, principal_extents,
    radius_ratio, read_surface, stl_bytes, vtu_string,
};
use std::path::PathBuf;

/// Arguments of `krossa mesh`.
#[derive(Debug, Clone, clap::Args)]
pub struct MeshArgs {
    /// Rock surface or point cloud to mesh (.stl, .obj, .ply), coordinates in metres.
    #[arg(
        long,
        conflicts_with = "generate",
        required_unless_present = "generate"
    )]
    pub input: Option<PathBuf>,
    /// Generate a crushed-aggregate-like rock instead of reading one.
    #[arg(long)]
    pub generate: bool,
    /// Seed of the generated rock and of the mesher's interior lattice.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Sieve size in metres (second-largest principal extent). Generated rocks get it;
    /// an input rock is scaled uniformly to it when given.
    #[arg(long)]
    pub size_m: Option<f64>,
    /// Elongation ratio I/L of a generated rock.
    #[arg(long, default_value_t = 0.75)]
    pub elongation: f64,
    /// Flatness ratio S/I of a generated rock.
    #[arg(long, default_value_t = 0.8)]
    pub flatness: f64,
    /// Relative element size l_e, in (0, 1).
    #[arg(long, default_value_t = 0.22)]
    pub element_size: f64,
    /// Dilation radius r_d in metres: each element's core is shrunk by it.
    #[arg(long, default_value_t = 0.0005)]
    pub dilation_m: f64,
    /// Mesh the exact hull of an input scan. By default the hull is coarsened to at most
    /// `--hull-vertices` vertices (an inner approximation, see `coarse_hull`) and scaled
    /// about its centroid to the exact hull's volume (so the rock keeps its mass), so
    /// that l_e is reachable; `quality.json` reports the exact scan hull beside it.
    #[arg(long)]
    pub exact_hull: bool,
    /// Most hull vertices of a coarsened scan hull (default round(1 / l_e²), 21 at 0.22).
    #[arg(long)]
    pub hull_vertices: Option<usize>,
    /// Output directory.
    #[arg(long)]
    pub out: PathBuf,
}

/// The quality report written as `quality.json`.
#[derive(Debug, serde::Serialize)]
struct Quality {
    source: String,
    elements: usize,
    nodes: usize,
    bonded_faces: usize,
    boundary_faces: usize,
    volume_m3: f64,
    hull_volume_m3: f64,
    relative_volume_error: f64,
    min_radius_ratio: f64,
    mean_radius_ratio: f64,
    mean_relative_element_size: f64,
    mean_relative_edge_diameter: f64,
    target_relative_element_size: f64,
    dilation_m: f64,
    min_inradius_m: f64,
    sieve_size_m: f64,
    hull_vertices: usize,
    scan_hull_volume_m3: Option<f64>,
    scan_hull_vertices: Option<usize>,
}

fn scaled_to(hull: ConvexPolyhedron, size_m: Option<f64>) -> Result<ConvexPolyhedron> {
    let Some(size) = size_m else { return Ok(hull) };
    if !(size > 0.0 && size.is_finite()) {
        bail!("--size-m {size}: expected a sieve size > 0 m");
    }
    let sieve = principal_extents(&hull)?[1];
    let c = hull.mass_properties()?.centroid_m;
    Ok(hull.scaled_about([c.x, c.y, c.z], size / sieve))
}

/// Runs `krossa mesh`.
pub fn run(args: &MeshArgs) -> Result<()> {
    let mut scan = None;
    let (hull, source) = match (&args.input, args.generate) {
        (Some(path), false) => {
            let name = path.display().to_string();
            let surface = read_surface(path)?;
            let hull = scaled_to(convex_hull(&surface.vertices, &name)?, args.size_m)?;
            let scan_volume = hull.mass_properties()?.volume_m3;
            scan = Some((scan_volume, hull.vertices.len()));
            let hull = if args.exact_hull {
                hull
            } else {
                let max_vertices = args
                    .hull_vertices
                    .unwrap_or((1.0 / (args.element_size * args.element_size)).round() as usize);
                let coarse = coarse_hull(&hull.vertices, max_vertices, &name)?;
                // Same volume (so mass) as the scan: scale about the centroid.
                let m = coarse.mass_properties()?;
                let f = (scan_volume / m.volume_m3).cbrt();
                let c = m.centroid_m;
                coarse.scaled_about([c.x, c.y, c.z], f)
            };
            (hull, name)
        }
        (None, true) => {
            let shape = RockShape {
                sieve_size_m: args.size_m.unwrap_or(0.1),
                elongation: args.elongation,
                flatness: args.flatness,
                ratio_spread: 0.0,
                ..RockShape::default()
            };
            let rock = generate_rock(&shape, args.seed).context("generating the rock")?;
            (rock, format!("generated (seed {})", args.seed))
        }
        _ => bail!("give exactly one of --input FILE or --generate"),
    };
    let options = MeshOptions {
        relative_element_size: args.element_size,
        seed: args.seed,
        ..MeshOptions::default()
    };
    let (mesh, q) = mesh_convex(&hull, &options)?;
    let cores = dilate(&mesh, args.dilation_m)?;
    let adjacency = face_adjacency(&mesh)?;
    let n = mesh.tets.len();
    let volume: Vec<f64> = (0..n).map(|t| mesh.tet_volume(t)).collect();
    let ratio: Vec<f64> = (0..n).map(|t| radius_ratio(&mesh.tet_points(t))).collect();
    let inradius: Vec<f64> = cores.iter().map(|c| c.inradius_m).collect();
    let mut bonds = vec![0.0; n];
    for f in &adjacency.shared {
        bonds[f.elements[0] as usize] += 1.0;
        bonds[f.elements[1] as usize] += 1.0;
    }
    let msh = MshMesh {
        tet_mesh: mesh.clone(),
        triangles: adjacency.boundary.iter().map(|f| f.nodes).collect(),
    };
    let report = Quality {
        source,
        elements: q.elements,
        nodes: q.nodes,
        bonded_faces: adjacency.shared.len(),
        boundary_faces: adjacency.boundary.len(),
        volume_m3: q.volume_m3,
        hull_volume_m3: q.hull_volume_m3,
        relative_volume_error: q.relative_volume_error,
        min_radius_ratio: q.min_radius_ratio,
        mean_radius_ratio: q.mean_radius_ratio,
        mean_relative_element_size: q.mean_relative_element_size,
        mean_relative_edge_diameter: q.mean_relative_edge_diameter,
        target_relative_element_size: args.element_size,
        dilation_m: args.dilation_m,
        min_inradius_m: inradius.iter().copied().fold(f64::INFINITY, f64::min),
        sieve_size_m: principal_extents(&hull)?[1],
        hull_vertices: hull.vertices.len(),
        scan_hull_volume_m3: scan.map(|s| s.0),
        scan_hull_vertices: scan.map(|s| s.1),
    };
    let mut out = OutDir::new(&args.out)?;
    out.add("rock.msh", msh_string(&msh, MshVersion::V4_1))?;
    out.add(
        "rock.vtu",
        vtu_string(
            &mesh,
            &[
                ("volume_m3", volume),
                ("radius_ratio", ratio),
                ("inradius_m", inradius),
                ("bonded_faces", bonds),
            ],
        ),
    )?;
    out.add("hull.stl", stl_bytes(&hull.to_trimesh()))?;
    out.add_json("quality.json", &report)?;
    out.commit()?;
    println!(
        "{}: {} elements, {} nodes, {} bonded faces; volume {:.6e} m3 (hull {:.6e}, rel. error {:.1e}); radius ratio min {:.3} mean {:.3}; l_e {:.3}",
        report.source,
        report.elements,
        report.nodes,
        report.bonded_faces,
        report.volume_m3,
        report.hull_volume_m3,
        report.relative_volume_error,
        report.min_radius_ratio,
        report.mean_radius_ratio,
        report.mean_relative_element_size
    );
    println!(
        "wrote rock.msh, rock.vtu, hull.stl, quality.json to {}",
        args.out.display()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(out: PathBuf) -> MeshArgs {
        MeshArgs {
            input: None,
            generate: true,
            seed: 2,
            size_m: Some(0.1),
            elongation: 0.75,
            flatness: 0.8,
            element_size: 0.22,
            dilation_m: 0.0005,
            exact_hull: false,
            hull_vertices: None,
            out,
        }
    }

    /// Generated rock → files; its hull.stl fed back as a scan → a mesh of the same volume
    /// (the STL is f32: 1e-6 relative) whose report has the fields.
    #[test]
    fn generate_then_mesh_the_stl() {
        let dir = std::env::temp_dir().join(format!("krossa-mesh-cmd-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        run(&args(dir.join("gen"))).unwrap();
        let q: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("gen/quality.json")).unwrap())
                .unwrap();
        for key in [
            "elements",
            "nodes",
            "bonded_faces",
            "volume_m3",
            "hull_volume_m3",
            "min_radius_ratio",
            "mean_radius_ratio",
            "mean_relative_element_size",
        ] {
            assert!(q.get(key).is_some(), "missing {key}");
        }
        assert!(q["min_radius_ratio"].as_f64().unwrap() >= 0.1);
        let read = krossa_geometry::read_msh(&dir.join("gen/rock.msh")).unwrap();
        assert_eq!(
            read.tet_mesh.tets.len() as u64,
            q["elements"].as_u64().unwrap()
        );
        let mut scan = args(dir.join("scan"));
        scan.generate = false;
        scan.size_m = None;
        scan.input = Some(dir.join("gen/hull.stl"));
        run(&scan).unwrap();
        let s: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("scan/quality.json")).unwrap())
                .unwrap();
        let (v0, v1) = (
            q["hull_volume_m3"].as_f64().unwrap(),
            s["hull_volume_m3"].as_f64().unwrap(),
        );
        assert!((v1 / v0 - 1.0).abs() < 1e-6, "{v0} {v1}");
        let mut bad = args(dir.join("bad"));
        bad.element_size = 1.0;
        assert!(
            run(&bad)
                .unwrap_err()
                .to_string()
                .contains("relative_element_size")
        );
        bad.element_size = 0.22;
        bad.dilation_m = 0.05;
        assert!(
            run(&bad)
                .unwrap_err()
                .to_string()
                .contains("dilation radius")
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
