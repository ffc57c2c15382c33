//! `krossa mesh`: a rock (STL/OBJ/PLY scan, gmsh MSH mesh, or generated) → convex hull →
//! dilated, bonded tetrahedral elements, written as gmsh MSH 4.1 (physical groups "rock"
//! and "surface"), VTK and a quality report.
//!
//! Sizing: `--element-size l_e` (default 0.22) or `--elements N` (the paper's n_b = 123
//! per rock; met within ±10 % by [`mesh_convex_to_count`]), never both.
//!
//! An `.msh` input (2.2 or 4.1) with tetrahedra is a mesh made elsewhere (gmsh, say): its
//! tetrahedra are **taken as given** (checked: positive orientation, faces shared by at
//! most two elements, cores that survive the dilation), so the sizing flags are refused
//! unless `--remesh` asks to mesh the convex hull of its nodes like a scan. An `.msh` with
//! triangles only is a surface and is meshed like an STL. For a given mesh the hull in
//! `quality.json` and `hull.stl` is the convex hull of its nodes, so a non-convex rock
//! shows its concavity as `relative_volume_error`.

use crate::output::OutDir;
use anyhow::{Context, Result, bail};
use krossa_geometry::{
    ConvexPolyhedron, MeshOptions, MeshQuality, MshMesh, MshVersion, Point, RockShape, TetMesh,
    coarse_hull, convex_hull, dilate, face_adjacency, generate_rock, mesh_convex,
    mesh_convex_to_count, mesh_quality, msh_string, principal_extents, radius_ratio, read_msh,
    read_surface, stl_bytes, vtu_string,
};
use std::path::{Path, PathBuf};

/// Relative element size when neither `--element-size` nor `--elements` is given.
const DEFAULT_ELEMENT_SIZE: f64 = 0.22;

/// Arguments of `krossa mesh`.
#[derive(Debug, Clone, clap::Args)]
pub struct MeshArgs {
    /// Rock to mesh, coordinates in metres: a surface or point cloud (.stl, .obj, .ply) or
    /// a gmsh mesh (.msh 2.2/4.1 ASCII; its tetrahedra are taken as given, see --remesh).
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
    /// Relative element size l_e, in (0, 1) [default: 0.22 unless --elements is given].
    #[arg(long, conflicts_with = "elements")]
    pub element_size: Option<f64>,
    /// Target element count of the rock (Table 1's n_b = 123), met within ±10 %: the
    /// relative element size is searched for it.
    #[arg(long)]
    pub elements: Option<usize>,
    /// Dilation radius r_d in metres: each element's core is shrunk by it.
    #[arg(long, default_value_t = 0.0005)]
    pub dilation_m: f64,
    /// Mesh the exact hull of an input scan. By default the hull is coarsened to at most
    /// `--hull-vertices` vertices (an inner approximation, see `coarse_hull`) and scaled
    /// about its centroid to the exact hull's volume (so the rock keeps its mass), so
    /// that l_e is reachable; `quality.json` reports the exact scan hull beside it.
    #[arg(long)]
    pub exact_hull: bool,
    /// Most hull vertices of a coarsened scan hull (default round(1 / l_e²), 21 at 0.22;
    /// with --elements N, round(N^(2/3)), 25 at 123).
    #[arg(long)]
    pub hull_vertices: Option<usize>,
    /// With an .msh input that has tetrahedra: remesh the convex hull of its nodes (like a
    /// scan) instead of taking its tetrahedra as given.
    #[arg(long)]
    pub remesh: bool,
    /// Output directory.
    #[arg(long)]
    pub out: PathBuf,
}

/// How the element size is set.
#[derive(Debug, Clone, Copy)]
enum Sizing {
    /// Relative element size l_e.
    Relative(f64),
    /// Target element count.
    Count(usize),
}

impl Sizing {
    fn of(args: &MeshArgs) -> Sizing {
        match (args.elements, args.element_size) {
            (Some(n), _) => Sizing::Count(n),
            (None, le) => Sizing::Relative(le.unwrap_or(DEFAULT_ELEMENT_SIZE)),
        }
    }

    /// Default vertex budget of a coarsened scan hull: as fine as the elements.
    fn hull_vertices(self) -> usize {
        match self {
            Sizing::Relative(le) => (1.0 / (le * le)).round() as usize,
            Sizing::Count(n) => (n as f64).powf(2.0 / 3.0).round() as usize,
        }
    }
}

/// The quality report written as `quality.json`.
#[derive(Debug, serde::Serialize)]
struct Quality {
    source: String,
    /// `relative_element_size`, `element_count` or `given` (an MSH mesh taken as it is).
    sizing: &'static str,
    elements: usize,
    requested_elements: Option<usize>,
    relative_count_error: Option<f64>,
    nodes: usize,
    bonded_faces: usize,
    boundary_faces: usize,
    volume_m3: f64,
    hull_volume_m3: f64,
    relative_volume_error: f64,
    min_radius_ratio: f64,
    mean_radius_ratio: f64,
    /// l_e as PHYSICS.md defines it: mean element equivalent diameter over the rock's.
    mean_relative_element_size: f64,
    /// l_e read from the edges: mean of 0.608 × mean edge length over the rock's diameter.
    mean_relative_edge_diameter: f64,
    target_relative_element_size: Option<f64>,
    /// The l_e the mesher was given (the searched one with `--elements`).
    mesher_relative_element_size: Option<f64>,
    /// Meshes the element-count search made.
    count_search_meshes: Option<usize>,
    dilation_m: f64,
    min_inradius_m: f64,
    sieve_size_m: f64,
    hull_vertices: usize,
    scan_hull_volume_m3: Option<f64>,
    scan_hull_vertices: Option<usize>,
}

fn check_size(size_m: Option<f64>) -> Result<Option<f64>> {
    match size_m {
        Some(size) if !(size > 0.0 && size.is_finite()) => {
            bail!("--size-m {size}: expected a sieve size > 0 m")
        }
        other => Ok(other),
    }
}

/// Uniform scale factor and centre that give `hull` the sieve size `size_m`.
fn scale_to(hull: &ConvexPolyhedron, size_m: Option<f64>) -> Result<Option<(Point, f64)>> {
    let Some(size) = check_size(size_m)? else {
        return Ok(None);
    };
    let sieve = principal_extents(hull)?[1];
    let c = hull.mass_properties()?.centroid_m;
    Ok(Some(([c.x, c.y, c.z], size / sieve)))
}

fn scaled_to(hull: ConvexPolyhedron, size_m: Option<f64>) -> Result<ConvexPolyhedron> {
    Ok(match scale_to(&hull, size_m)? {
        Some((c, f)) => hull.scaled_about(c, f),
        None => hull,
    })
}

fn is_msh(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("msh"))
}

/// The tetrahedra of an MSH file as a mesh of only the nodes they use (gmsh files also
/// list the nodes of points, curves and surfaces), in first-use order.
fn used_nodes(mesh: &TetMesh) -> TetMesh {
    let mut remap = vec![u32::MAX; mesh.nodes.len()];
    let mut nodes = Vec::new();
    let tets = mesh
        .tets
        .iter()
        .map(|t| {
            t.map(|v| {
                let v = v as usize;
                if remap[v] == u32::MAX {
                    remap[v] = nodes.len() as u32;
                    nodes.push(mesh.nodes[v]);
                }
                remap[v]
            })
        })
        .collect();
    TetMesh { nodes, tets }
}

/// What the command meshes: a hull to mesh (with the scan's exact hull when coarsened), or
/// a given mesh with the hull of its nodes.
enum Rock {
    Hull {
        hull: ConvexPolyhedron,
        scan: Option<(f64, usize)>,
    },
    Given {
        mesh: TetMesh,
        hull: ConvexPolyhedron,
    },
}

/// A scan's points → (coarsened, volume-kept) hull, with the exact scan hull's volume and
/// vertex count.
fn scan_hull(points: &[Point], name: &str, args: &MeshArgs, sizing: Sizing) -> Result<Rock> {
    let hull = scaled_to(convex_hull(points, name)?, args.size_m)?;
    let scan_volume = hull.mass_properties()?.volume_m3;
    let scan = Some((scan_volume, hull.vertices.len()));
    let hull = if args.exact_hull {
        hull
    } else {
        let max_vertices = args.hull_vertices.unwrap_or(sizing.hull_vertices());
        let coarse = coarse_hull(&hull.vertices, max_vertices, name)?;
        // Same volume (so mass) as the scan: scale about the centroid.
        let m = coarse.mass_properties()?;
        let f = (scan_volume / m.volume_m3).cbrt();
        let c = m.centroid_m;
        coarse.scaled_about([c.x, c.y, c.z], f)
    };
    Ok(Rock::Hull { hull, scan })
}

fn read_rock(path: &Path, args: &MeshArgs, sizing: Sizing) -> Result<Rock> {
    let name = path.display().to_string();
    if !is_msh(path) {
        let surface = read_surface(path)?;
        return scan_hull(&surface.vertices, &name, args, sizing);
    }
    let msh = read_msh(path)?;
    if msh.tet_mesh.tets.is_empty() {
        if msh.triangles.is_empty() {
            bail!("{name}: expected tetrahedra (type 4) or triangles (type 2), found neither");
        }
        let mut used = vec![false; msh.tet_mesh.nodes.len()];
        for t in &msh.triangles {
            for &v in t {
                used[v as usize] = true;
            }
        }
        let points: Vec<Point> = (0..used.len())
            .filter(|&i| used[i])
            .map(|i| msh.tet_mesh.nodes[i])
            .collect();
        return scan_hull(&points, &name, args, sizing);
    }
    let mesh = used_nodes(&msh.tet_mesh);
    if args.remesh {
        return scan_hull(&mesh.nodes, &name, args, sizing);
    }
    if args.elements.is_some() || args.element_size.is_some() {
        bail!(
            "{name}: the tetrahedra of an .msh input are taken as given, so --elements and \
             --element-size do not apply; add --remesh to remesh the hull of its nodes"
        );
    }
    let hull = convex_hull(&mesh.nodes, &name)?;
    let (mesh, hull) = match scale_to(&hull, args.size_m)? {
        Some((c, f)) => {
            let scale = |p: &Point| [0, 1, 2].map(|k| c[k] + f * (p[k] - c[k]));
            let nodes = mesh.nodes.iter().map(scale).collect();
            (
                TetMesh {
                    nodes,
                    tets: mesh.tets,
                },
                hull.scaled_about(c, f),
            )
        }
        None => (mesh, hull),
    };
    mesh.validate()
        .with_context(|| format!("{name}: the tetrahedra taken as given"))?;
    Ok(Rock::Given { mesh, hull })
}

/// The mesh and the sizing fields of the report.
struct Meshed {
    mesh: TetMesh,
    quality: MeshQuality,
    sizing: &'static str,
    requested_elements: Option<usize>,
    target_relative_element_size: Option<f64>,
    mesher_relative_element_size: Option<f64>,
    count_search_meshes: Option<usize>,
}

fn mesh_rock(
    hull: &ConvexPolyhedron,
    sizing: Sizing,
    seed: u64,
    dilation_m: f64,
) -> Result<Meshed> {
    let options = MeshOptions {
        seed,
        min_inradius_m: dilation_m,
        ..MeshOptions::default()
    };
    Ok(match sizing {
        Sizing::Relative(le) => {
            let (mesh, quality) = mesh_convex(
                hull,
                &MeshOptions {
                    relative_element_size: le,
                    ..options
                },
            )?;
            Meshed {
                mesh,
                quality,
                sizing: "relative_element_size",
                requested_elements: None,
                target_relative_element_size: Some(le),
                mesher_relative_element_size: Some(le),
                count_search_meshes: None,
            }
        }
        Sizing::Count(n) => {
            let c = mesh_convex_to_count(hull, n, &options)?;
            Meshed {
                mesh: c.mesh,
                quality: c.quality,
                sizing: "element_count",
                requested_elements: Some(n),
                target_relative_element_size: None,
                mesher_relative_element_size: Some(c.relative_element_size),
                count_search_meshes: Some(c.tries),
            }
        }
    })
}

/// Runs `krossa mesh`.
pub fn run(args: &MeshArgs) -> Result<()> {
    let sizing = Sizing::of(args);
    let (rock, source) = match (&args.input, args.generate) {
        (Some(path), false) => (read_rock(path, args, sizing)?, path.display().to_string()),
        (None, true) => {
            let shape = RockShape {
                sieve_size_m: check_size(args.size_m)?.unwrap_or(0.1),
                elongation: args.elongation,
                flatness: args.flatness,
                ratio_spread: 0.0,
                ..RockShape::default()
            };
            let hull = generate_rock(&shape, args.seed).context("generating the rock")?;
            (
                Rock::Hull { hull, scan: None },
                format!("generated (seed {})", args.seed),
            )
        }
        _ => bail!("give exactly one of --input FILE or --generate"),
    };
    let (meshed, hull, scan) = match rock {
        Rock::Hull { hull, scan } => (
            mesh_rock(&hull, sizing, args.seed, args.dilation_m)?,
            hull,
            scan,
        ),
        Rock::Given { mesh, hull } => {
            let quality = mesh_quality(&mesh, hull.mass_properties()?.volume_m3);
            let meshed = Meshed {
                mesh,
                quality,
                sizing: "given",
                requested_elements: None,
                target_relative_element_size: None,
                mesher_relative_element_size: None,
                count_search_meshes: None,
            };
            (meshed, hull, None)
        }
    };
    let (mesh, q) = (&meshed.mesh, &meshed.quality);
    let cores = dilate(mesh, args.dilation_m)?;
    let adjacency = face_adjacency(mesh).with_context(|| format!("{source}: face adjacency"))?;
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
        sizing: meshed.sizing,
        elements: q.elements,
        requested_elements: meshed.requested_elements,
        relative_count_error: meshed
            .requested_elements
            .map(|r| (q.elements as f64 - r as f64) / r as f64),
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
        target_relative_element_size: meshed.target_relative_element_size,
        mesher_relative_element_size: meshed.mesher_relative_element_size,
        count_search_meshes: meshed.count_search_meshes,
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
            mesh,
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
    let requested = report
        .requested_elements
        .map_or(String::new(), |r| format!(" (requested {r})"));
    println!(
        "{}: {} elements{requested}, {} nodes, {} bonded faces; volume {:.6e} m3 (hull {:.6e}, rel. error {:.1e}); radius ratio min {:.3} mean {:.3}; l_e {:.3} (edge reading {:.3})",
        report.source,
        report.elements,
        report.nodes,
        report.bonded_faces,
        report.volume_m3,
        report.hull_volume_m3,
        report.relative_volume_error,
        report.min_radius_ratio,
        report.mean_radius_ratio,
        report.mean_relative_element_size,
        report.mean_relative_edge_diameter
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
            element_size: Some(0.22),
            elements: None,
            dilation_m: 0.0005,
            exact_hull: false,
            hull_vertices: None,
            remesh: false,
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
        bad.element_size = Some(1.0);
        assert!(
            run(&bad)
                .unwrap_err()
                .to_string()
                .contains("relative_element_size")
        );
        bad.element_size = Some(0.22);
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
