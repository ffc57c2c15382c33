//! Output: VTK XML unstructured grids (.vtu) of the bodies and the walls, ParaView
//! collections (.pvd), and the wall load series as CSV.
//!
//! VTU is written by hand: the format is small, and vtkio 0.7 has no polyhedron faces.
//! Tests read the files back with an independent reader (VTK's own, through Python).
//!
//! **Encodings** ([`VtuEncoding`]). Binary: every array lives in one
//! `<AppendedData encoding="raw">` block after the conventional underscore, values
//! little-endian (`byte_order="LittleEndian"`); the XML part names each array's `offset`
//! into that block. Raw ([`VtuEncoding::Raw`]): each array preceded by its byte count as a
//! little-endian UInt64 (`header_type="UInt64"`). Compressed, the default
//! ([`VtuEncoding::Zlib`], `compressor="vtkZLibDataCompressor"`): each array cut into
//! blocks of 32 KiB, each block zlib-compressed (miniz_oxide, level 6), preceded by VTK's
//! header of UInt64s: block count, block size, size of the last partial block (0 when it is
//! full), then each block's compressed size. ASCII (`format="ascii"`): one tuple per line,
//! floats in the shortest decimal form that reads back to the same f64, so all encodings
//! hold the same numbers bit for bit. Index arrays (connectivity, offsets, faces,
//! faceoffsets and the id fields) are Int32 when every value fits, Int64 otherwise.
//!
//! Sizes, for the 2646-element Brazilian disc in motion (`validation/tests/vtu_readback.rs`):
//! raw binary is about half the size of ASCII (mantissas do not shrink), zlib about a third
//! (zero and constant fields, ids and connectivity compress well).
//!
//! **Cells.** A body whose core is a tetrahedron is a `VTK_TETRA` (10), its vertices
//! ordered so that the triangle (0, 1, 2) faces the fourth by the right-hand rule (VTK's
//! orientation); any other core is a `VTK_POLYHEDRON` (42) with its faces (`faces`,
//! `faceoffsets`, −1 for a non-polyhedral cell; both arrays only when the frame holds a
//! polyhedron). Wall triangles are `VTK_TRIANGLE` (5). Points are the cores' vertices at
//! the current pose (the dilation radius is not drawn), each body's own.
//!
//! **Invariant:** the same world gives the same bytes (for a given encoding); the two
//! encodings of one world read back to identical points, cells and fields.

use std::fmt::Write as _;

use glam::DVec3;

use crate::{DemError, WallLoad, World};

/// How a VTU file stores its arrays (see the module doc).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum VtuEncoding {
    /// Binary, zlib-compressed blocks in one appended block: the smallest files.
    #[default]
    Zlib,
    /// Binary, uncompressed, in one appended block: the fastest to write.
    Raw,
    /// Human-readable text: one tuple per line, shortest round-trip decimals.
    Ascii,
}

/// Uncompressed size of one zlib block (VTK's default).
const ZLIB_BLOCK: usize = 1 << 15;
/// zlib level (miniz_oxide's default).
const ZLIB_LEVEL: u8 = 6;

/// VTK cell type of a tetrahedron.
const VTK_TETRA: u8 = 10;
/// VTK cell type of a polyhedron given by its faces.
const VTK_POLYHEDRON: u8 = 42;
/// VTK cell type of a triangle.
const VTK_TRIANGLE: u8 = 5;

/// A value type of a VTK data array.
trait VtkScalar: Copy {
    /// The VTK type name.
    const TYPE: &'static str;
    fn push_le(self, out: &mut Vec<u8>);
    fn push_ascii(self, out: &mut String);
}

macro_rules! vtk_scalar {
    ($t:ty, $name:literal, $fmt:literal) => {
        impl VtkScalar for $t {
            const TYPE: &'static str = $name;
            fn push_le(self, out: &mut Vec<u8>) {
                out.extend_from_slice(&self.to_le_bytes());
            }
            fn push_ascii(self, out: &mut String) {
                let _ = write!(out, $fmt, self);
            }
        }
    };
}
vtk_scalar!(f64, "Float64", "{:e}");
vtk_scalar!(i32, "Int32", "{}");
vtk_scalar!(i64, "Int64", "{}");
vtk_scalar!(u8, "UInt8", "{}");

/// One unstructured-grid piece being written: the XML so far and the appended block.
struct VtuWriter {
    encoding: VtuEncoding,
    xml: String,
    appended: Vec<u8>,
}

impl VtuWriter {
    /// The opening of the file up to its `<Piece>` tag.
    fn new(encoding: VtuEncoding, points: usize, cells: usize) -> Self {
        let compressor = match encoding {
            VtuEncoding::Zlib => r#" compressor="vtkZLibDataCompressor""#,
            VtuEncoding::Raw | VtuEncoding::Ascii => "",
        };
        let mut xml = format!(
            "<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" \
             byte_order=\"LittleEndian\" header_type=\"UInt64\"{compressor}>\n\
             <UnstructuredGrid>\n",
        );
        let _ = writeln!(
            xml,
            r#"<Piece NumberOfPoints="{points}" NumberOfCells="{cells}">"#
        );
        Self {
            encoding,
            xml,
            appended: Vec::new(),
        }
    }

    /// An XML line as it is.
    fn tag(&mut self, line: &str) {
        self.xml.push_str(line);
        self.xml.push('\n');
    }

    /// A data array of `values.len() / components` tuples.
    fn array<T: VtkScalar>(&mut self, name: &str, components: usize, values: &[T]) {
        let ty = T::TYPE;
        let comps = if components > 1 {
            format!(r#" NumberOfComponents="{components}""#)
        } else {
            String::new()
        };
        match self.encoding {
            VtuEncoding::Ascii => {
                let _ = writeln!(
                    self.xml,
                    r#"<DataArray type="{ty}" Name="{name}"{comps} format="ascii">"#
                );
                for tuple in values.chunks(components.max(1)) {
                    for (k, v) in tuple.iter().enumerate() {
                        if k > 0 {
                            self.xml.push(' ');
                        }
                        v.push_ascii(&mut self.xml);
                    }
                    self.xml.push('\n');
                }
                self.xml.push_str("</DataArray>\n");
            }
            VtuEncoding::Raw | VtuEncoding::Zlib => {
                let offset = self.appended.len();
                let _ = writeln!(
                    self.xml,
                    r#"<DataArray type="{ty}" Name="{name}"{comps} format="appended" offset="{offset}"/>"#
                );
                let mut data = Vec::with_capacity(std::mem::size_of_val(values));
                for &v in values {
                    v.push_le(&mut data);
                }
                if self.encoding == VtuEncoding::Raw {
                    self.appended
                        .extend_from_slice(&(data.len() as u64).to_le_bytes());
                    self.appended.extend_from_slice(&data);
                } else {
                    let blocks: Vec<Vec<u8>> = data
                        .chunks(ZLIB_BLOCK)
                        .map(|b| miniz_oxide::deflate::compress_to_vec_zlib(b, ZLIB_LEVEL))
                        .collect();
                    let last = data.len() % ZLIB_BLOCK;
                    let header = [blocks.len(), ZLIB_BLOCK, last]
                        .into_iter()
                        .chain(blocks.iter().map(Vec::len));
                    for h in header {
                        self.appended.extend_from_slice(&(h as u64).to_le_bytes());
                    }
                    for b in &blocks {
                        self.appended.extend_from_slice(b);
                    }
                }
            }
        }
    }

    /// A 3-component Float64 array.
    fn vectors(&mut self, name: &str, values: impl Iterator<Item = DVec3>) {
        let flat: Vec<f64> = values.flat_map(|v| v.to_array()).collect();
        self.array(name, 3, &flat);
    }

    /// A 1-component Float64 array.
    fn scalars(&mut self, name: &str, values: impl Iterator<Item = f64>) {
        let flat: Vec<f64> = values.collect();
        self.array(name, 1, &flat);
    }

    /// An integer array, Int32 when every value fits, Int64 otherwise.
    fn indices(&mut self, name: &str, values: &[i64]) {
        let narrow: Option<Vec<i32>> = values.iter().map(|&v| i32::try_from(v).ok()).collect();
        match narrow {
            Some(v) => self.array(name, 1, &v),
            None => self.array(name, 1, values),
        }
    }

    /// Closes the piece and the file: the XML, then (binary) the appended block.
    fn finish(mut self) -> Vec<u8> {
        self.xml.push_str("</Piece>\n</UnstructuredGrid>\n");
        let mut out = self.xml.into_bytes();
        if self.encoding != VtuEncoding::Ascii {
            out.extend_from_slice(b"<AppendedData encoding=\"raw\">\n_");
            out.extend_from_slice(&self.appended);
            out.extend_from_slice(b"\n</AppendedData>\n");
        }
        out.extend_from_slice(b"</VTKFile>\n");
        out
    }
}

/// The order of a tetrahedron's vertices that VTK expects: (0, 1, 2) facing the fourth.
fn vtk_tetra_order(v: &[DVec3]) -> [usize; 4] {
    if (v[1] - v[0]).cross(v[2] - v[0]).dot(v[3] - v[0]) >= 0.0 {
        [0, 1, 2, 3]
    } else {
        [0, 2, 1, 3]
    }
}

/// The active bodies at the current poses: `VTK_TETRA` cells for tetrahedral cores,
/// `VTK_POLYHEDRON` cells for the others (see the module doc), with cell data
/// `velocity` (m/s), `angular_velocity` (rad/s, world frame), `body_id`, `rock_id`
/// ([`World::rock_ids`]), `fragment_id` ([`World::fragment_ids`]) and `damage` (the
/// largest damage over the body's node springs, [`World::element_damage`]).
///
/// # Errors
/// Those of [`World::fragment_ids`].
pub fn bodies_vtu(world: &World, encoding: VtuEncoding) -> Result<Vec<u8>, DemError> {
    let b = world.bodies();
    let ids: Vec<usize> = (0..b.len()).filter(|&i| b.active[i]).collect();
    let rock = world.rock_ids();
    let fragment = world.fragment_ids()?;
    let damage = world.element_damage();
    let mut points: Vec<DVec3> = Vec::new();
    let mut conn: Vec<i64> = Vec::new();
    let mut offsets: Vec<i64> = Vec::with_capacity(ids.len());
    let mut types: Vec<u8> = Vec::with_capacity(ids.len());
    let mut faces: Vec<i64> = Vec::new();
    let mut face_offsets: Vec<i64> = Vec::with_capacity(ids.len());
    for &i in &ids {
        let shape = &b.shapes[b.shape[i] as usize];
        let vertices = shape.vertices();
        let base = points.len() as i64;
        points.extend(vertices.iter().map(|v| b.position[i] + b.rotation[i] * *v));
        if vertices.len() == 4 {
            conn.extend(vtk_tetra_order(vertices).map(|k| base + k as i64));
            types.push(VTK_TETRA);
            face_offsets.push(-1);
        } else {
            conn.extend((0..vertices.len() as i64).map(|k| base + k));
            types.push(VTK_POLYHEDRON);
            faces.push(shape.faces().len() as i64);
            for f in 0..shape.faces().len() {
                let lp = shape.face_vertices(f);
                faces.push(lp.len() as i64);
                faces.extend(lp.iter().map(|&v| base + v as i64));
            }
            face_offsets.push(faces.len() as i64);
        }
        offsets.push(conn.len() as i64);
    }
    let mut w = VtuWriter::new(encoding, points.len(), ids.len());
    w.tag("<Points>");
    w.vectors("Points", points.iter().copied());
    w.tag("</Points>\n<Cells>");
    w.indices("connectivity", &conn);
    w.indices("offsets", &offsets);
    w.array("types", 1, &types);
    if types.contains(&VTK_POLYHEDRON) {
        w.indices("faces", &faces);
        w.indices("faceoffsets", &face_offsets);
    }
    w.tag("</Cells>\n<CellData Vectors=\"velocity\" Scalars=\"fragment_id\">");
    w.vectors("velocity", ids.iter().map(|&i| b.velocity[i]));
    w.vectors(
        "angular_velocity",
        ids.iter().map(|&i| world.angular_velocity(i)),
    );
    let of = |field: &[u32]| -> Vec<i64> { ids.iter().map(|&i| i64::from(field[i])).collect() };
    w.indices(
        "body_id",
        &ids.iter().map(|&i| i as i64).collect::<Vec<_>>(),
    );
    w.indices("rock_id", &of(&rock));
    w.indices("fragment_id", &of(&fragment));
    w.scalars("damage", ids.iter().map(|&i| damage[i]));
    w.tag("</CellData>");
    Ok(w.finish())
}

/// Wall `w` at the current time as triangles, with cell data `force` (N, averaged over
/// the frame interval, as given), `pressure` (Pa: normal component / area), and the
/// cumulative wear record of the run ([`World::wall_wear`]): `wear_depth` (m, Archard
/// (k_w/H) W / A), `wear_work` (J, W = Σ F_n |v_slip| dt) and `peak_pressure` (Pa, the
/// largest sample-interval mean normal pressure).
pub fn wall_vtu(
    world: &World,
    w: usize,
    triangle_force_n: &[DVec3],
    encoding: VtuEncoding,
) -> Vec<u8> {
    let mesh = &world.walls()[w].mesh;
    let posed = world.posed_wall(w).unwrap_or_default();
    let tris = mesh.triangles();
    let mut out = VtuWriter::new(encoding, posed.vertices.len(), tris.len());
    out.tag("<Points>");
    out.vectors("Points", posed.vertices.iter().copied());
    out.tag("</Points>\n<Cells>");
    let conn: Vec<i64> = tris.iter().flat_map(|t| t.map(i64::from)).collect();
    out.indices("connectivity", &conn);
    let offsets: Vec<i64> = (1..=tris.len() as i64).map(|k| 3 * k).collect();
    out.indices("offsets", &offsets);
    out.array("types", 1, &vec![VTK_TRIANGLE; tris.len()]);
    out.tag("</Cells>\n<CellData Vectors=\"force\" Scalars=\"pressure\">");
    let force = |t: usize| triangle_force_n.get(t).copied().unwrap_or(DVec3::ZERO);
    out.vectors("force", (0..tris.len()).map(force));
    out.scalars(
        "pressure",
        (0..tris.len()).map(|t| force(t).dot(posed.normals[t]).abs() / mesh.triangle_area(t)),
    );
    match world.wall_wear().get(w) {
        Some(wear) => {
            out.scalars("wear_depth", world.wear_depth_m(w).into_iter());
            out.scalars("wear_work", wear.work_j.iter().copied());
            out.scalars("peak_pressure", wear.peak_pressure_pa.iter().copied());
        }
        None => {
            for name in ["wear_depth", "wear_work", "peak_pressure"] {
                out.scalars(name, std::iter::repeat_n(0.0, tris.len()));
            }
        }
    }
    out.tag("</CellData>");
    out.finish()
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
