//! Output: VTK XML unstructured grids (.vtu, ASCII, written by hand: the format is small
//! and this avoids a dependency for one writer), the wall load series as CSV, and atomic
//! file writes.

use std::fmt::Write as _;

use glam::DVec3;

use crate::{WallLoad, World};

fn vec_array(out: &mut String, name: &str, values: impl Iterator<Item = DVec3>) {
    let _ = writeln!(
        out,
        r#"<DataArray type="Float64" Name="{name}" NumberOfComponents="3" format="ascii">"#
    );
    for v in values {
        let _ = writeln!(out, "{:e} {:e} {:e}", v.x, v.y, v.z);
    }
    out.push_str("</DataArray>\n");
}

fn int_array(out: &mut String, ty: &str, name: &str, values: impl Iterator<Item = i64>) {
    let _ = writeln!(
        out,
        r#"<DataArray type="{ty}" Name="{name}" format="ascii">"#
    );
    for v in values {
        let _ = write!(out, "{v} ");
    }
    out.push_str("\n</DataArray>\n");
}

/// The active bodies as VTK polyhedron cells (type 42) of their cores, with cell data
/// `velocity` (m/s), `angular_velocity` (rad/s) and `body_id`.
pub fn bodies_vtu(world: &World) -> String {
    let b = world.bodies();
    let ids: Vec<usize> = (0..b.len()).filter(|&i| b.active[i]).collect();
    let mut points: Vec<DVec3> = Vec::new();
    let mut conn: Vec<i64> = Vec::new();
    let mut offsets: Vec<i64> = Vec::new();
    let mut faces: Vec<i64> = Vec::new();
    let mut face_offsets: Vec<i64> = Vec::new();
    for &i in &ids {
        let shape = &b.shapes[b.shape[i] as usize];
        let base = points.len() as i64;
        points.extend(
            shape
                .vertices()
                .iter()
                .map(|v| b.position[i] + b.rotation[i] * *v),
        );
        conn.extend((0..shape.vertices().len() as i64).map(|k| base + k));
        offsets.push(conn.len() as i64);
        faces.push(shape.faces().len() as i64);
        for f in 0..shape.faces().len() {
            let lp = shape.face_vertices(f);
            faces.push(lp.len() as i64);
            faces.extend(lp.iter().map(|&v| base + v as i64));
        }
        face_offsets.push(faces.len() as i64);
    }
    let mut s = vtu_header(points.len(), ids.len());
    s.push_str("<Points>\n");
    vec_array(&mut s, "Points", points.iter().copied());
    s.push_str("</Points>\n<Cells>\n");
    int_array(&mut s, "Int64", "connectivity", conn.into_iter());
    int_array(&mut s, "Int64", "offsets", offsets.into_iter());
    int_array(&mut s, "UInt8", "types", ids.iter().map(|_| 42));
    int_array(&mut s, "Int64", "faces", faces.into_iter());
    int_array(&mut s, "Int64", "faceoffsets", face_offsets.into_iter());
    s.push_str("</Cells>\n<CellData Vectors=\"velocity\">\n");
    vec_array(&mut s, "velocity", ids.iter().map(|&i| b.velocity[i]));
    vec_array(
        &mut s,
        "angular_velocity",
        ids.iter().map(|&i| world.angular_velocity(i)),
    );
    int_array(&mut s, "Int64", "body_id", ids.iter().map(|&i| i as i64));
    s.push_str("</CellData>\n</Piece>\n</UnstructuredGrid>\n</VTKFile>\n");
    s
}

/// The opening of an unstructured-grid VTU file up to its `<Piece>` tag.
fn vtu_header(points: usize, cells: usize) -> String {
    let mut s = String::from(
        r#"<?xml version="1.0"?>
<VTKFile type="UnstructuredGrid" version="1.0" byte_order="LittleEndian" header_type="UInt64">
<UnstructuredGrid>
"#,
    );
    let _ = writeln!(
        s,
        r#"<Piece NumberOfPoints="{points}" NumberOfCells="{cells}">"#
    );
    s
}

fn scalar_array(out: &mut String, name: &str, values: impl Iterator<Item = f64>) {
    let _ = writeln!(
        out,
        r#"<DataArray type="Float64" Name="{name}" format="ascii">"#
    );
    for v in values {
        let _ = write!(out, "{v:e} ");
    }
    out.push_str("\n</DataArray>\n");
}

/// Wall `w` at the current time as triangles, with cell data `force` (N, averaged over
/// the frame interval, as given), `pressure` (Pa: normal component / area), and the
/// cumulative wear record of the run ([`World::wall_wear`]): `wear_depth` (m, Archard
/// (k_w/H) W / A), `wear_work` (J, W = Σ F_n |v_slip| dt) and `peak_pressure` (Pa, the
/// largest sample-interval mean normal pressure).
pub fn wall_vtu(world: &World, w: usize, triangle_force_n: &[DVec3]) -> String {
    let posed = &world.posed_walls()[w];
    let mesh = &world.walls()[w].mesh;
    let tris = mesh.triangles();
    let mut s = vtu_header(posed.vertices.len(), tris.len());
    s.push_str("<Points>\n");
    vec_array(&mut s, "Points", posed.vertices.iter().copied());
    s.push_str("</Points>\n<Cells>\n");
    int_array(
        &mut s,
        "Int64",
        "connectivity",
        tris.iter().flat_map(|t| t.map(|v| v as i64)),
    );
    int_array(
        &mut s,
        "Int64",
        "offsets",
        (1..=tris.len() as i64).map(|k| 3 * k),
    );
    int_array(&mut s, "UInt8", "types", tris.iter().map(|_| 5));
    s.push_str("</Cells>\n<CellData Vectors=\"force\" Scalars=\"pressure\">\n");
    let force = |t: usize| triangle_force_n.get(t).copied().unwrap_or(DVec3::ZERO);
    vec_array(&mut s, "force", (0..tris.len()).map(force));
    scalar_array(
        &mut s,
        "pressure",
        (0..tris.len()).map(|t| force(t).dot(posed.normals[t]).abs() / mesh.triangle_area(t)),
    );
    let zero = || std::iter::repeat_n(0.0, tris.len());
    match world.wall_wear().get(w) {
        Some(wear) => {
            scalar_array(&mut s, "wear_depth", world.wear_depth_m(w).into_iter());
            scalar_array(&mut s, "wear_work", wear.work_j.iter().copied());
            scalar_array(
                &mut s,
                "peak_pressure",
                wear.peak_pressure_pa.iter().copied(),
            );
        }
        None => {
            for name in ["wear_depth", "wear_work", "peak_pressure"] {
                scalar_array(&mut s, name, zero());
            }
        }
    }
    s.push_str("</CellData>\n</Piece>\n</UnstructuredGrid>\n</VTKFile>\n");
    s
}

/// A ParaView collection (.pvd) listing `(time_s, file name)` frames.
pub fn pvd_collection(frames: &[(f64, String)]) -> String {
    let mut s = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\">\n<Collection>\n",
    );
    for (t, f) in frames {
        let _ = writeln!(
            s,
            r#"<DataSet timestep="{t:e}" group="" part="0" file="{f}"/>"#
        );
    }
    s.push_str("</Collection>\n</VTKFile>\n");
    s
}

/// Wall force and moment series: one row per sample interval, each value the average
/// over the steps of that interval.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct WallSeries {
    names: Vec<String>,
    rows: Vec<(f64, Vec<WallLoad>)>,
}

impl WallSeries {
    /// A series for the walls of `world`.
    pub fn new(world: &World) -> Self {
        Self {
            names: world.walls().iter().map(|w| w.name.clone()).collect(),
            rows: Vec::new(),
        }
    }
    /// Appends the averages since the previous sample, stamped at the world's time.
    pub fn sample(&mut self, world: &mut World) {
        if let Some(loads) = world.take_wall_samples() {
            self.rows.push((world.time_s(), loads));
        }
    }
    /// Rows so far: (time at the end of the interval, averaged loads per wall).
    pub fn rows(&self) -> &[(f64, Vec<WallLoad>)] {
        &self.rows
    }
    /// Column names: `time_s`, then per wall `<name>_fx_n, _fy_n, _fz_n, _mx_nm, _my_nm,
    /// _mz_nm`.
    pub fn columns(&self) -> Vec<String> {
        let mut cols = vec!["time_s".to_string()];
        for n in &self.names {
            for c in ["fx_n", "fy_n", "fz_n", "mx_nm", "my_nm", "mz_nm"] {
                cols.push(format!("{n}_{c}"));
            }
        }
        cols
    }

    /// The CSV header line with its newline, written by the `csv` crate (a wall name with
    /// a comma, quote or newline is quoted).
    pub fn csv_header(&self) -> String {
        let mut w = csv::WriterBuilder::new()
            .terminator(csv::Terminator::Any(b'\n'))
            .from_writer(Vec::new());
        // Writing to a Vec cannot fail; a failure would leave the header empty, which
        // every reader rejects.
        let _ = w.write_record(self.columns());
        let bytes = w.into_inner().unwrap_or_default();
        String::from_utf8(bytes).unwrap_or_default()
    }

    /// One CSV row with its newline: the time, then force and moment of each wall
    /// (shortest round-trip `{:e}` numbers, so a reader gets the values bit for bit).
    pub fn csv_row(time_s: f64, loads: &[WallLoad]) -> String {
        let mut s = format!("{time_s:e}");
        for l in loads {
            for v in [l.force_n, l.moment_nm] {
                let _ = write!(s, ",{:e},{:e},{:e}", v.x, v.y, v.z);
            }
        }
        s.push('\n');
        s
    }

    /// CSV text: [`WallSeries::csv_header`], then one [`WallSeries::csv_row`] per sample.
    pub fn to_csv(&self) -> String {
        let mut s = self.csv_header();
        for (t, loads) in &self.rows {
            s.push_str(&Self::csv_row(*t, loads));
        }
        s
    }
}
