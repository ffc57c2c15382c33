//! Mesh I/O: STL (ASCII, binary), OBJ, PLY (ASCII, binary little-endian) surfaces and
//! point clouds; gmsh MSH 2.2 and 4.1 ASCII (tetrahedra and triangles) read and write;
//! VTK XML unstructured grid (`.vtu`, ASCII) with per-element fields; binary STL out.
//!
//! Why the VTU writer is hand-written rather than vtkio: vtkio is only on crates.io as
//! 0.7.0-rc2 and brings nom, quick-xml and serde into a crate that needs one 60-line
//! writer of a fixed layout; on the project's 2-core machines that is build time for no
//! gain. The file is plain VTK XML that ParaView opens.
//!
//! **Invariant:** bad input is an error naming the file, the place (line, or byte offset
//! for binary data) and what was expected; nothing here panics on input.

use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::Path;

use crate::error::{GeometryError, Result};
use crate::types::{Point, TetMesh, TriMesh, check_finite, signed_tet_volume};

fn io_err(path: &Path, error: std::io::Error) -> GeometryError {
    GeometryError::Io {
        path: path.to_path_buf(),
        error,
    }
}

fn parse_err(path: &Path, place: String, expected: &str, found: &str) -> GeometryError {
    let mut found = found.to_string();
    if found.len() > 60 {
        found.truncate(found.char_indices().nth(60).map_or(found.len(), |(i, _)| i));
        found.push('…');
    }
    GeometryError::Parse {
        path: path.to_path_buf(),
        place,
        expected: expected.to_string(),
        found,
    }
}

fn line_place(line: usize) -> String {
    format!("line {line}")
}

/// The place of an unexpected end of a text file: the line after its last.
fn eof_line(bytes: &[u8]) -> String {
    let lines = bytes.iter().filter(|&&c| c == b'\n').count()
        + usize::from(bytes.last().is_some_and(|&c| c != b'\n'));
    format!("line {} (end of file)", lines + 1)
}

fn read_bytes(path: &Path) -> Result<Vec<u8>> {
    let bytes = std::fs::read(path).map_err(|e| io_err(path, e))?;
    if bytes.is_empty() {
        return Err(parse_err(
            path,
            "byte offset 0".into(),
            "a non-empty file",
            "an empty file",
        ));
    }
    Ok(bytes)
}

fn ext(path: &Path) -> String {
    path.extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase()
}

/// Reads a surface or point cloud (`.stl`, `.obj`, `.ply`) by extension. A point cloud
/// comes back with no triangles. Coordinates must be finite.
pub fn read_surface(path: &Path) -> Result<TriMesh> {
    let mesh = match ext(path).as_str() {
        "stl" => read_stl(path)?,
        "obj" => read_obj(path)?,
        "ply" => read_ply(path)?,
        _ => {
            return Err(GeometryError::UnsupportedFormat {
                path: path.to_path_buf(),
                expected: ".stl, .obj, .ply".into(),
            });
        }
    };
    // Every reader rejects non-finite coordinates and empty files with their place;
    // this is the backstop of the documented contract.
    check_finite(&mesh.vertices, &path.display().to_string())?;
    Ok(mesh)
}

/// Merges bit-identical vertices (STL stores each triangle's corners separately).
struct Welder {
    map: HashMap<[u64; 3], u32>,
    vertices: Vec<Point>,
}

impl Welder {
    fn new() -> Self {
        Welder {
            map: HashMap::new(),
            vertices: Vec::new(),
        }
    }
    fn add(&mut self, p: Point) -> u32 {
        let key = p.map(|c| if c == 0.0 { 0 } else { c.to_bits() });
        let n = self.vertices.len() as u32;
        *self.map.entry(key).or_insert_with(|| {
            self.vertices.push(p);
            n
        })
    }
}

/// Reads an ASCII or binary STL. Binary is recognised by its size (84 + 50 n bytes) or by
/// a header that does not start with `solid`.
pub fn read_stl(path: &Path) -> Result<TriMesh> {
    let bytes = read_bytes(path)?;
    let binary_size = |b: &[u8]| {
        b.len() >= 84 && {
            let n = u32::from_le_bytes([b[80], b[81], b[82], b[83]]) as usize;
            b.len() == 84 + 50 * n
        }
    };
    let looks_ascii = bytes.trim_ascii_start().starts_with(b"solid");
    if looks_ascii && !binary_size(&bytes) {
        read_stl_ascii(path, &bytes)
    } else {
        read_stl_binary(path, &bytes)
    }
}

fn read_stl_binary(path: &Path, b: &[u8]) -> Result<TriMesh> {
    if b.len() < 84 {
        return Err(parse_err(
            path,
            format!("byte offset {}", b.len()),
            "an 80-byte header and a 4-byte triangle count (binary STL)",
            &format!("end of file after {} bytes", b.len()),
        ));
    }
    let n = u32::from_le_bytes([b[80], b[81], b[82], b[83]]) as usize;
    let need = 84 + 50 * n;
    if b.len() < need {
        let complete = (b.len() - 84) / 50;
        return Err(parse_err(
            path,
            format!("byte offset {}", 84 + 50 * complete),
            &format!("{n} triangles of 50 bytes ({need} bytes in all)"),
            &format!(
                "end of file after {} bytes (truncated in triangle {complete})",
                b.len()
            ),
        ));
    }
    let mut w = Welder::new();
    let mut triangles = Vec::with_capacity(n);
    let f = |o: usize| f32::from_le_bytes([b[o], b[o + 1], b[o + 2], b[o + 3]]) as f64;
    for t in 0..n {
        let o = 84 + 50 * t + 12;
        let mut tri = [0u32; 3];
        for (k, slot) in tri.iter_mut().enumerate() {
            let q = o + 12 * k;
            let p = [f(q), f(q + 4), f(q + 8)];
            if p.iter().any(|c| !c.is_finite()) {
                return Err(parse_err(
                    path,
                    format!("byte offset {q}"),
                    "finite vertex coordinates",
                    &format!("{p:?}"),
                ));
            }
            *slot = w.add(p);
        }
        triangles.push(tri);
    }
    if triangles.is_empty() {
        return Err(parse_err(
            path,
            "byte offset 80".into(),
            "a triangle count of at least 1 (binary STL)",
            "0",
        ));
    }
    Ok(TriMesh {
        vertices: w.vertices,
        triangles,
    })
}

fn parse_f64(path: &Path, line: usize, tok: Option<&str>, what: &str) -> Result<f64> {
    let tok = tok.ok_or_else(|| parse_err(path, line_place(line), what, "end of line"))?;
    let v: f64 = tok
        .parse()
        .map_err(|_| parse_err(path, line_place(line), what, tok))?;
    if !v.is_finite() {
        return Err(parse_err(
            path,
            line_place(line),
            &format!("{what} (finite)"),
            tok,
        ));
    }
    Ok(v)
}

fn text<'a>(path: &Path, bytes: &'a [u8]) -> Result<&'a str> {
    std::str::from_utf8(bytes).map_err(|e| {
        parse_err(
            path,
            format!("byte offset {}", e.valid_up_to()),
            "UTF-8/ASCII text",
            "invalid bytes",
        )
    })
}

fn read_stl_ascii(path: &Path, bytes: &[u8]) -> Result<TriMesh> {
    let s = text(path, bytes)?;
    let mut w = Welder::new();
    let mut triangles = Vec::new();
    let mut corner = Vec::with_capacity(3);
    for (i, line) in s.lines().enumerate() {
        let ln = i + 1;
        let mut tok = line.split_whitespace();
        match tok.next() {
            Some("vertex") => {
                let p = [
                    parse_f64(path, ln, tok.next(), "x coordinate")?,
                    parse_f64(path, ln, tok.next(), "y coordinate")?,
                    parse_f64(path, ln, tok.next(), "z coordinate")?,
                ];
                if corner.len() == 3 {
                    return Err(parse_err(
                        path,
                        line_place(ln),
                        "endloop after 3 vertices",
                        "a 4th vertex",
                    ));
                }
                corner.push(w.add(p));
            }
            Some("endfacet") => {
                if corner.len() != 3 {
                    return Err(parse_err(
                        path,
                        line_place(ln),
                        "3 vertices per facet",
                        &format!("{}", corner.len()),
                    ));
                }
                triangles.push([corner[0], corner[1], corner[2]]);
                corner.clear();
            }
            Some("solid" | "facet" | "outer" | "endloop" | "endsolid") | None => {}
            Some(other) => {
                return Err(parse_err(
                    path,
                    line_place(ln),
                    "an ASCII STL keyword (facet, vertex, ...)",
                    other,
                ));
            }
        }
    }
    if !corner.is_empty() {
        return Err(parse_err(
            path,
            eof_line(bytes),
            "`endfacet` closing the last facet",
            "end of file",
        ));
    }
    if triangles.is_empty() {
        return Err(parse_err(
            path,
            eof_line(bytes),
            "at least one facet",
            "none",
        ));
    }
    Ok(TriMesh {
        vertices: w.vertices,
        triangles,
    })
}

/// Reads a Wavefront OBJ (`v` and `f` records; polygons are fan-triangulated, `v/t/n`
/// and negative indices accepted). A file with only `v` records is a point cloud.
pub fn read_obj(path: &Path) -> Result<TriMesh> {
    let bytes = read_bytes(path)?;
    let s = text(path, &bytes)?;
    let mut vertices = Vec::new();
    let mut triangles = Vec::new();
    for (i, line) in s.lines().enumerate() {
        let ln = i + 1;
        let mut tok = line.split_whitespace();
        match tok.next() {
            Some("v") => vertices.push([
                parse_f64(path, ln, tok.next(), "x coordinate")?,
                parse_f64(path, ln, tok.next(), "y coordinate")?,
                parse_f64(path, ln, tok.next(), "z coordinate")?,
            ]),
            Some("f") => {
                let mut idx = Vec::new();
                for t in tok {
                    let first = t.split('/').next().unwrap_or("");
                    let v: i64 = first
                        .parse()
                        .map_err(|_| parse_err(path, line_place(ln), "a vertex index", t))?;
                    let n = vertices.len() as i64;
                    let k = if v > 0 { v - 1 } else { n + v };
                    if k < 0 || k >= n {
                        return Err(parse_err(
                            path,
                            line_place(ln),
                            &format!("a vertex index in 1..={n} (or -{n}..=-1)"),
                            t,
                        ));
                    }
                    idx.push(k as u32);
                }
                if idx.len() < 3 {
                    return Err(parse_err(
                        path,
                        line_place(ln),
                        "a face of at least 3 vertices",
                        line,
                    ));
                }
                for k in 1..idx.len() - 1 {
                    triangles.push([idx[0], idx[k], idx[k + 1]]);
                }
            }
            _ => {}
        }
    }
    if vertices.is_empty() {
        return Err(parse_err(
            path,
            eof_line(&bytes),
            "at least one `v` record",
            "none",
        ));
    }
    Ok(TriMesh {
        vertices,
        triangles,
    })
}

#[derive(Clone, Copy)]
enum PlyType {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl PlyType {
    fn parse(s: &str) -> Option<PlyType> {
        Some(match s {
            "char" | "int8" => PlyType::I8,
            "uchar" | "uint8" => PlyType::U8,
            "short" | "int16" => PlyType::I16,
            "ushort" | "uint16" => PlyType::U16,
            "int" | "int32" => PlyType::I32,
            "uint" | "uint32" => PlyType::U32,
            "float" | "float32" => PlyType::F32,
            "double" | "float64" => PlyType::F64,
            _ => return None,
        })
    }
    fn size(self) -> usize {
        match self {
            PlyType::I8 | PlyType::U8 => 1,
            PlyType::I16 | PlyType::U16 => 2,
            PlyType::I32 | PlyType::U32 | PlyType::F32 => 4,
            PlyType::F64 => 8,
        }
    }
    fn read(self, b: &[u8]) -> f64 {
        match self {
            PlyType::I8 => b[0] as i8 as f64,
            PlyType::U8 => b[0] as f64,
            PlyType::I16 => i16::from_le_bytes([b[0], b[1]]) as f64,
            PlyType::U16 => u16::from_le_bytes([b[0], b[1]]) as f64,
            PlyType::I32 => i32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
            PlyType::U32 => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
            PlyType::F32 => f32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
            PlyType::F64 => f64::from_le_bytes([b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7]]),
        }
    }
}

struct PlyProp {
    name: String,
    ty: PlyType,
    /// Count type of a list property.
    list: Option<PlyType>,
}

struct PlyElement {
    name: String,
    count: usize,
    props: Vec<PlyProp>,
    /// Header line of the `element` record.
    line: usize,
}

impl PlyType {
    fn is_integer(self) -> bool {
        !matches!(self, PlyType::F32 | PlyType::F64)
    }
}

/// A face index as read (a float for ASCII data, any PLY type for binary) checked to be
/// a whole number in `0..=u32::MAX`.
fn ply_index(v: f64) -> Option<u32> {
    (v.fract() == 0.0 && (0.0..=u32::MAX as f64).contains(&v)).then_some(v as u32)
}

/// Reads a PLY (ASCII or binary little-endian) with a `vertex` element (`x`, `y`, `z`) and
/// an optional `face` element (a `vertex_indices`/`vertex_index` list; polygons are
/// fan-triangulated). Without faces it is a point cloud. Face indices must be whole
/// numbers naming a vertex of the file; list counts must be of an integer type.
pub fn read_ply(path: &Path) -> Result<TriMesh> {
    let b = read_bytes(path)?;
    if !b.starts_with(b"ply") {
        return Err(parse_err(
            path,
            line_place(1),
            "the magic word `ply`",
            &String::from_utf8_lossy(&b[..b.len().min(10)]),
        ));
    }
    // Header.
    let mut pos = 0usize;
    let mut ln = 0usize;
    let mut format = None;
    let mut elements: Vec<PlyElement> = Vec::new();
    loop {
        let Some(end) = b[pos..].iter().position(|&c| c == b'\n') else {
            return Err(parse_err(
                path,
                line_place(ln + 1),
                "`end_header`",
                "end of file",
            ));
        };
        let line = String::from_utf8_lossy(&b[pos..pos + end])
            .trim()
            .to_string();
        pos += end + 1;
        ln += 1;
        let tok: Vec<&str> = line.split_whitespace().collect();
        match tok.first().copied() {
            Some("format") => {
                format = Some(match tok.get(1).copied() {
                    Some("ascii") => false,
                    Some("binary_little_endian") => true,
                    other => {
                        return Err(parse_err(
                            path,
                            line_place(ln),
                            "format ascii or binary_little_endian",
                            other.unwrap_or(""),
                        ));
                    }
                })
            }
            Some("element") => {
                let count = tok
                    .get(2)
                    .and_then(|c| c.parse().ok())
                    .ok_or_else(|| parse_err(path, line_place(ln), "element NAME COUNT", &line))?;
                elements.push(PlyElement {
                    name: tok.get(1).unwrap_or(&"").to_string(),
                    count,
                    props: Vec::new(),
                    line: ln,
                });
            }
            Some("property") => {
                let bad = || {
                    parse_err(
                        path,
                        line_place(ln),
                        "property TYPE NAME or property list COUNT_TYPE TYPE NAME (known types, an integer count type)",
                        &line,
                    )
                };
                let prop = if tok.get(1) == Some(&"list") {
                    PlyProp {
                        list: Some(
                            tok.get(2)
                                .and_then(|t| PlyType::parse(t))
                                .filter(|t| t.is_integer())
                                .ok_or_else(bad)?,
                        ),
                        ty: tok.get(3).and_then(|t| PlyType::parse(t)).ok_or_else(bad)?,
                        name: tok.get(4).ok_or_else(bad)?.to_string(),
                    }
                } else {
                    PlyProp {
                        list: None,
                        ty: tok.get(1).and_then(|t| PlyType::parse(t)).ok_or_else(bad)?,
                        name: tok.get(2).ok_or_else(bad)?.to_string(),
                    }
                };
                elements.last_mut().ok_or_else(bad)?.props.push(prop);
            }
            Some("end_header") => break,
            _ => {}
        }
    }
    let binary = format.ok_or_else(|| {
        parse_err(
            path,
            line_place(ln),
            "a `format` line in the header",
            "none",
        )
    })?;
    let mut vertices = Vec::new();
    // Polygons with the place they were read from (checked once every vertex is known).
    let mut polygons: Vec<(Vec<u32>, String)> = Vec::new();
    let ascii_lines: Vec<&[u8]> = if binary {
        Vec::new()
    } else {
        let mut lines: Vec<&[u8]> = b[pos..].split(|&c| c == b'\n').collect();
        // The piece after a final newline is not a line.
        lines.pop_if(|l| l.is_empty());
        lines
    };
    let mut line_idx = 0usize;
    for el in &elements {
        let is_vertex = el.name == "vertex";
        let xyz: Vec<Option<usize>> = ["x", "y", "z"]
            .iter()
            .map(|n| el.props.iter().position(|p| p.name == *n))
            .collect();
        let face_list = el
            .props
            .iter()
            .position(|p| p.name == "vertex_indices" || p.name == "vertex_index");
        if is_vertex
            && xyz
                .iter()
                .any(|x| x.is_none_or(|i| el.props[i].list.is_some()))
        {
            return Err(parse_err(
                path,
                line_place(el.line),
                "scalar vertex properties x, y and z",
                "a missing or list property",
            ));
        }
        let is_face = el.name == "face" && face_list.is_some();
        if binary && el.props.is_empty() {
            // Records without properties take no bytes.
            continue;
        }
        for _ in 0..el.count {
            let mut values: Vec<f64> = Vec::with_capacity(el.props.len());
            let mut list_values: Vec<u32> = Vec::new();
            let place;
            if binary {
                place = format!("byte offset {pos}");
                for (pi, p) in el.props.iter().enumerate() {
                    let need = |pos: usize, n: Option<usize>| match n {
                        Some(n) if n <= b.len().saturating_sub(pos) => Ok(n),
                        _ => Err(parse_err(
                            path,
                            format!("byte offset {pos}"),
                            &format!("more bytes of element `{}`", el.name),
                            "end of file",
                        )),
                    };
                    match p.list {
                        None => {
                            let n = need(pos, Some(p.ty.size()))?;
                            let v = p.ty.read(&b[pos..]);
                            if is_vertex && xyz.contains(&Some(pi)) && !v.is_finite() {
                                return Err(parse_err(
                                    path,
                                    format!("byte offset {pos}"),
                                    &format!("a finite vertex coordinate `{}`", p.name),
                                    &v.to_string(),
                                ));
                            }
                            values.push(v);
                            pos += n;
                        }
                        Some(ct) => {
                            let n_pos = pos;
                            pos += need(pos, Some(ct.size()))?;
                            let count = ct.read(&b[n_pos..]);
                            let Some(n) = ply_index(count) else {
                                return Err(parse_err(
                                    path,
                                    format!("byte offset {n_pos}"),
                                    "a list length >= 0",
                                    &count.to_string(),
                                ));
                            };
                            let n = n as usize;
                            let bytes = need(pos, n.checked_mul(p.ty.size()))?;
                            if Some(pi) == face_list {
                                for k in 0..n {
                                    let at = pos + k * p.ty.size();
                                    let v = p.ty.read(&b[at..]);
                                    list_values.push(ply_index(v).ok_or_else(|| {
                                        parse_err(
                                            path,
                                            format!("byte offset {at}"),
                                            "a vertex index (a whole number >= 0)",
                                            &v.to_string(),
                                        )
                                    })?);
                                }
                            }
                            pos += bytes;
                            values.push(f64::NAN);
                        }
                    }
                }
            } else {
                let lno = ln + line_idx + 1;
                place = line_place(lno);
                let line = ascii_lines.get(line_idx).ok_or_else(|| {
                    parse_err(
                        path,
                        line_place(lno),
                        &format!("a `{}` record", el.name),
                        "end of file",
                    )
                })?;
                line_idx += 1;
                let s = String::from_utf8_lossy(line);
                let mut tok = s.split_whitespace();
                for (pi, p) in el.props.iter().enumerate() {
                    match p.list {
                        None => values.push(parse_f64(
                            path,
                            lno,
                            tok.next(),
                            &format!("property `{}`", p.name),
                        )?),
                        Some(_) => {
                            let t = tok.next();
                            let n: usize = t.and_then(|t| t.parse().ok()).ok_or_else(|| {
                                parse_err(
                                    path,
                                    line_place(lno),
                                    "a list length (a whole number >= 0)",
                                    t.unwrap_or("end of line"),
                                )
                            })?;
                            for _ in 0..n {
                                let v = parse_f64(path, lno, tok.next(), "a list entry")?;
                                if Some(pi) == face_list {
                                    list_values.push(ply_index(v).ok_or_else(|| {
                                        parse_err(
                                            path,
                                            line_place(lno),
                                            "a vertex index (a whole number >= 0)",
                                            &v.to_string(),
                                        )
                                    })?);
                                }
                            }
                            values.push(f64::NAN);
                        }
                    }
                }
            }
            if is_vertex {
                let p = [0, 1, 2].map(|k| xyz[k].map_or(0.0, |i| values[i]));
                vertices.push(p);
            } else if is_face {
                if list_values.len() < 3 {
                    return Err(parse_err(
                        path,
                        place,
                        "a face of at least 3 vertices",
                        &format!("{} vertices", list_values.len()),
                    ));
                }
                polygons.push((list_values, place));
            }
        }
    }
    if vertices.is_empty() {
        return Err(parse_err(
            path,
            if binary {
                format!("byte offset {}", b.len())
            } else {
                eof_line(&b)
            },
            "at least one vertex",
            "none",
        ));
    }
    let mut triangles = Vec::new();
    for (idx, place) in polygons {
        if let Some(&i) = idx.iter().find(|&&i| i as usize >= vertices.len()) {
            return Err(parse_err(
                path,
                place,
                &format!("vertex indices in 0..{}", vertices.len()),
                &i.to_string(),
            ));
        }
        for k in 1..idx.len() - 1 {
            triangles.push([idx[0], idx[k], idx[k + 1]]);
        }
    }
    Ok(TriMesh {
        vertices,
        triangles,
    })
}

/// Writes a binary STL of a triangle surface (f32 coordinates, normals from the corners).
pub fn write_stl(path: &Path, mesh: &TriMesh) -> Result<()> {
    std::fs::write(path, stl_bytes(mesh)).map_err(|e| io_err(path, e))
}

/// The binary STL bytes of a surface.
pub fn stl_bytes(mesh: &TriMesh) -> Vec<u8> {
    let mut out = Vec::with_capacity(84 + 50 * mesh.triangles.len());
    let mut header = [b' '; 80];
    header[..22].copy_from_slice(b"krossa binary STL mesh");
    out.extend_from_slice(&header);
    out.extend_from_slice(&(mesh.triangles.len() as u32).to_le_bytes());
    for t in &mesh.triangles {
        let [a, b, c] = t.map(|i| mesh.vertices[i as usize]);
        let n = crate::types::cross(crate::types::sub(b, a), crate::types::sub(c, a));
        let l = crate::types::norm(n);
        let n = if l > 0.0 { n.map(|x| x / l) } else { [0.0; 3] };
        for p in [n, a, b, c] {
            for x in p {
                out.extend_from_slice(&(x as f32).to_le_bytes());
            }
        }
        out.extend_from_slice(&[0, 0]);
    }
    out
}

/// A gmsh mesh: tetrahedra and triangles over one node list.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MshMesh {
    /// Nodes and tetrahedra (positively oriented: negatively oriented input tetrahedra are
    /// reordered by swapping their last two nodes).
    pub tet_mesh: TetMesh,
    /// Triangles (e.g. the boundary), node indices.
    pub triangles: Vec<[u32; 3]>,
}

/// gmsh MSH ASCII format version to write.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MshVersion {
    /// Version 2.2.
    V2_2,
    /// Version 4.1.
    V4_1,
}

/// Physical group of the boundary triangles in written MSH files: `(dimension, tag, name)`.
const MSH_SURFACE_GROUP: (u8, u8, &str) = (2, 1, "surface");
/// Physical group of the tetrahedra in written MSH files: `(dimension, tag, name)`.
const MSH_ROCK_GROUP: (u8, u8, &str) = (3, 2, "rock");

/// Writes MSH ASCII: every tetrahedron (type 4) and the given triangles (type 2), with
/// physical groups (see [`msh_string`]).
pub fn write_msh(path: &Path, mesh: &MshMesh, version: MshVersion) -> Result<()> {
    std::fs::write(path, msh_string(mesh, version)).map_err(|e| io_err(path, e))
}

/// The MSH ASCII text of a mesh (node and element tags start at 1).
///
/// Both versions carry `$PhysicalNames` with a volume group `"rock"` (dimension 3,
/// physical tag 2) holding the tetrahedra and a surface group `"surface"` (dimension 2,
/// physical tag 1) holding the triangles, so gmsh and meshio show the rock and its
/// boundary by name. MSH 4.1 has one surface entity (tag 1, physical tag 1) and one volume
/// entity (tag 1, physical tag 2, bounded by surface 1); every node is listed under the
/// volume entity (gmsh resolves node tags globally). MSH 2.2 gives each element the tags
/// `PHYSICAL ELEMENTARY` = `1 1` (triangles) or `2 1` (tetrahedra).
pub fn msh_string(mesh: &MshMesh, version: MshVersion) -> String {
    let nodes = &mesh.tet_mesh.nodes;
    let tets = &mesh.tet_mesh.tets;
    let tris = &mesh.triangles;
    let (surface_dim, surface_tag, surface_name) = MSH_SURFACE_GROUP;
    let (rock_dim, rock_tag, rock_name) = MSH_ROCK_GROUP;
    let physical_names = format!(
        "$PhysicalNames\n2\n{surface_dim} {surface_tag} \"{surface_name}\"\n{rock_dim} {rock_tag} \"{rock_name}\"\n$EndPhysicalNames\n"
    );
    let mut s = String::with_capacity(64 * (nodes.len() + tets.len()));
    match version {
        MshVersion::V2_2 => {
            s.push_str("$MeshFormat\n2.2 0 8\n$EndMeshFormat\n");
            s.push_str(&physical_names);
            s.push_str("$Nodes\n");
            let _ = writeln!(s, "{}", nodes.len());
            for (i, p) in nodes.iter().enumerate() {
                let _ = writeln!(s, "{} {:e} {:e} {:e}", i + 1, p[0], p[1], p[2]);
            }
            s.push_str("$EndNodes\n$Elements\n");
            let _ = writeln!(s, "{}", tris.len() + tets.len());
            let mut id = 1;
            for t in tris {
                let _ = writeln!(
                    s,
                    "{id} 2 2 {surface_tag} 1 {} {} {}",
                    t[0] + 1,
                    t[1] + 1,
                    t[2] + 1
                );
                id += 1;
            }
            for t in tets {
                let _ = writeln!(
                    s,
                    "{id} 4 2 {rock_tag} 1 {} {} {} {}",
                    t[0] + 1,
                    t[1] + 1,
                    t[2] + 1,
                    t[3] + 1
                );
                id += 1;
            }
            s.push_str("$EndElements\n");
        }
        MshVersion::V4_1 => {
            let mut lo = [f64::MAX; 3];
            let mut hi = [f64::MIN; 3];
            for p in nodes {
                for k in 0..3 {
                    lo[k] = lo[k].min(p[k]);
                    hi[k] = hi[k].max(p[k]);
                }
            }
            if nodes.is_empty() {
                (lo, hi) = ([0.0; 3], [0.0; 3]);
            }
            s.push_str("$MeshFormat\n4.1 0 8\n$EndMeshFormat\n");
            s.push_str(&physical_names);
            s.push_str("$Entities\n0 0 1 1\n");
            let bbox = format!(
                "{:e} {:e} {:e} {:e} {:e} {:e}",
                lo[0], lo[1], lo[2], hi[0], hi[1], hi[2]
            );
            // Surface 1: one physical tag, no bounding curves. Volume 1: one physical
            // tag, bounded by surface 1.
            let _ = writeln!(s, "1 {bbox} 1 {surface_tag} 0");
            let _ = writeln!(s, "1 {bbox} 1 {rock_tag} 1 1");
            s.push_str("$EndEntities\n$Nodes\n");
            let n = nodes.len();
            let _ = writeln!(s, "1 {n} 1 {n}");
            let _ = writeln!(s, "3 1 0 {n}");
            for i in 0..n {
                let _ = writeln!(s, "{}", i + 1);
            }
            for p in nodes {
                let _ = writeln!(s, "{:e} {:e} {:e}", p[0], p[1], p[2]);
            }
            s.push_str("$EndNodes\n$Elements\n");
            let total = tris.len() + tets.len();
            let blocks = usize::from(!tris.is_empty()) + usize::from(!tets.is_empty());
            let _ = writeln!(s, "{blocks} {total} 1 {total}");
            let mut id = 1;
            if !tris.is_empty() {
                let _ = writeln!(s, "2 1 2 {}", tris.len());
                for t in tris {
                    let _ = writeln!(s, "{id} {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1);
                    id += 1;
                }
            }
            if !tets.is_empty() {
                let _ = writeln!(s, "3 1 4 {}", tets.len());
                for t in tets {
                    let _ = writeln!(
                        s,
                        "{id} {} {} {} {}",
                        t[0] + 1,
                        t[1] + 1,
                        t[2] + 1,
                        t[3] + 1
                    );
                    id += 1;
                }
            }
            s.push_str("$EndElements\n");
        }
    }
    s
}

struct Lines<'a> {
    path: &'a Path,
    it: std::iter::Enumerate<std::str::Lines<'a>>,
    line: usize,
}

impl<'a> Lines<'a> {
    fn next_line(&mut self, expected: &str) -> Result<&'a str> {
        match self.it.next() {
            Some((i, l)) => {
                self.line = i + 1;
                Ok(l.trim())
            }
            None => Err(parse_err(
                self.path,
                line_place(self.line + 1),
                expected,
                "end of file",
            )),
        }
    }
    fn err(&self, expected: &str, found: &str) -> GeometryError {
        parse_err(self.path, line_place(self.line), expected, found)
    }
    fn numbers<T: std::str::FromStr>(&mut self, n: usize, expected: &str) -> Result<Vec<T>> {
        let l = self.next_line(expected)?;
        let v: Vec<T> = l
            .split_whitespace()
            .take(n)
            .map(|t| t.parse())
            .collect::<std::result::Result<_, _>>()
            .map_err(|_| self.err(expected, l))?;
        if v.len() < n && n != usize::MAX {
            return Err(self.err(expected, l));
        }
        Ok(v)
    }
}

/// Reads gmsh MSH 2.2 or 4.1 ASCII: nodes, tetrahedra (type 4) and triangles (type 2);
/// other element types are skipped. Other versions and binary files are errors, so are a
/// node tag defined twice and a flat (zero-volume) tetrahedron: every tetrahedron read is
/// positively oriented, so the mesh passes [`TetMesh::validate`].
pub fn read_msh(path: &Path) -> Result<MshMesh> {
    let bytes = read_bytes(path)?;
    let s = text(path, &bytes)?;
    let mut r = Lines {
        path,
        it: s.lines().enumerate(),
        line: 0,
    };
    let mut version = None;
    let mut tag_to_index: HashMap<u64, u32> = HashMap::new();
    let mut nodes: Vec<Point> = Vec::new();
    let mut tets_tags: Vec<([u64; 4], usize)> = Vec::new();
    let mut tris_tags: Vec<([u64; 3], usize)> = Vec::new();
    while let Some((i, l)) = r.it.next() {
        r.line = i + 1;
        match l.trim() {
            "$MeshFormat" => {
                let f = r.next_line("`VERSION FILE-TYPE DATA-SIZE`")?;
                let tok: Vec<&str> = f.split_whitespace().collect();
                let v = match tok.first().copied() {
                    Some("2.2") => 2,
                    Some("4.1") => 4,
                    other => return Err(r.err("MSH version 2.2 or 4.1", other.unwrap_or(""))),
                };
                if tok.get(1) != Some(&"0") {
                    return Err(r.err("file-type 0 (ASCII)", tok.get(1).unwrap_or(&"")));
                }
                version = Some(v);
            }
            "$Nodes" => {
                let v = version.ok_or_else(|| r.err("$MeshFormat before $Nodes", "$Nodes"))?;
                if v == 2 {
                    let n = r.numbers::<usize>(1, "the number of nodes")?[0];
                    for _ in 0..n {
                        let l = r.next_line("`TAG X Y Z`")?;
                        let mut t = l.split_whitespace();
                        let tag: u64 = t
                            .next()
                            .and_then(|x| x.parse().ok())
                            .ok_or_else(|| r.err("`TAG X Y Z`", l))?;
                        let ln = r.line;
                        let p = [
                            parse_f64(path, ln, t.next(), "x coordinate")?,
                            parse_f64(path, ln, t.next(), "y coordinate")?,
                            parse_f64(path, ln, t.next(), "z coordinate")?,
                        ];
                        if tag_to_index.insert(tag, nodes.len() as u32).is_some() {
                            return Err(r.err("a node tag not defined before", l));
                        }
                        nodes.push(p);
                    }
                } else {
                    let h = r.numbers::<usize>(4, "`NUM-BLOCKS NUM-NODES MIN-TAG MAX-TAG`")?;
                    for _ in 0..h[0] {
                        let b =
                            r.numbers::<usize>(4, "`ENTITY-DIM ENTITY-TAG PARAMETRIC NUM-NODES`")?;
                        if b[2] != 0 {
                            return Err(r.err("parametric = 0", "parametric nodes"));
                        }
                        // No capacity from the count: it is unchecked until the lines are read.
                        let mut tags = Vec::new();
                        for _ in 0..b[3] {
                            tags.push((r.numbers::<u64>(1, "a node tag")?[0], r.line));
                        }
                        for (tag, tag_line) in tags {
                            let l = r.next_line("`X Y Z`")?;
                            let mut t = l.split_whitespace();
                            let ln = r.line;
                            let p = [
                                parse_f64(path, ln, t.next(), "x coordinate")?,
                                parse_f64(path, ln, t.next(), "y coordinate")?,
                                parse_f64(path, ln, t.next(), "z coordinate")?,
                            ];
                            if tag_to_index.insert(tag, nodes.len() as u32).is_some() {
                                return Err(parse_err(
                                    path,
                                    line_place(tag_line),
                                    "a node tag not defined before",
                                    &tag.to_string(),
                                ));
                            }
                            nodes.push(p);
                        }
                    }
                }
            }
            "$Elements" => {
                let v =
                    version.ok_or_else(|| r.err("$MeshFormat before $Elements", "$Elements"))?;
                if v == 2 {
                    let n = r.numbers::<usize>(1, "the number of elements")?[0];
                    for _ in 0..n {
                        let x = r.numbers::<u64>(usize::MAX, "`TAG TYPE NUM-TAGS ...`")?;
                        if x.len() < 3 {
                            return Err(r.err(
                                "`TAG TYPE NUM-TAGS TAGS... NODES...`",
                                "fewer than 3 numbers",
                            ));
                        }
                        let l = &x;
                        let skip =
                            usize::try_from(x[2]).map_or(usize::MAX, |n| n.saturating_add(3));
                        let nodes_of = &l[skip.min(l.len())..];
                        match x[1] {
                            4 if nodes_of.len() >= 4 => tets_tags.push((
                                [nodes_of[0], nodes_of[1], nodes_of[2], nodes_of[3]],
                                r.line,
                            )),
                            2 if nodes_of.len() >= 3 => {
                                tris_tags.push(([nodes_of[0], nodes_of[1], nodes_of[2]], r.line))
                            }
                            4 | 2 => return Err(r.err("the element's node tags", "too few")),
                            _ => {}
                        }
                    }
                } else {
                    let h = r.numbers::<usize>(4, "`NUM-BLOCKS NUM-ELEMENTS MIN-TAG MAX-TAG`")?;
                    for _ in 0..h[0] {
                        let b = r.numbers::<usize>(
                            4,
                            "`ENTITY-DIM ENTITY-TAG ELEMENT-TYPE NUM-ELEMENTS`",
                        )?;
                        for _ in 0..b[3] {
                            match b[2] {
                                4 => {
                                    let e = r.numbers::<u64>(5, "`TAG N1 N2 N3 N4`")?;
                                    tets_tags.push(([e[1], e[2], e[3], e[4]], r.line));
                                }
                                2 => {
                                    let e = r.numbers::<u64>(4, "`TAG N1 N2 N3`")?;
                                    tris_tags.push(([e[1], e[2], e[3]], r.line));
                                }
                                _ => {
                                    r.next_line("an element")?;
                                }
                            }
                        }
                    }
                }
            }
            _ => {}
        }
    }
    if version.is_none() {
        return Err(parse_err(
            path,
            line_place(1),
            "a $MeshFormat section",
            "none",
        ));
    }
    let resolve = |tag: u64, line: usize| {
        tag_to_index.get(&tag).copied().ok_or_else(|| {
            parse_err(
                path,
                line_place(line),
                "a node tag defined in $Nodes",
                &tag.to_string(),
            )
        })
    };
    let mut tets = Vec::with_capacity(tets_tags.len());
    for (t, line) in tets_tags {
        let mut k = [
            resolve(t[0], line)?,
            resolve(t[1], line)?,
            resolve(t[2], line)?,
            resolve(t[3], line)?,
        ];
        let volume = |k: [u32; 4]| {
            let c = k.map(|i| nodes[i as usize]);
            signed_tet_volume(c[0], c[1], c[2], c[3])
        };
        if volume(k) < 0.0 {
            k.swap(2, 3);
        }
        let v = volume(k);
        if !(v > 0.0 && v.is_finite()) {
            return Err(parse_err(
                path,
                line_place(line),
                "a tetrahedron of non-zero, finite volume",
                &format!("nodes {t:?} with signed volume {v:e} m^3"),
            ));
        }
        tets.push(k);
    }
    let mut triangles = Vec::with_capacity(tris_tags.len());
    for (t, line) in tris_tags {
        triangles.push([
            resolve(t[0], line)?,
            resolve(t[1], line)?,
            resolve(t[2], line)?,
        ]);
    }
    Ok(MshMesh {
        tet_mesh: TetMesh { nodes, tets },
        triangles,
    })
}

/// Writes a VTK XML unstructured grid (`.vtu`, ASCII) of the tetrahedra with per-element
/// scalar fields `(name, one value per element)`.
pub fn write_vtu(path: &Path, mesh: &TetMesh, cell_fields: &[(&str, Vec<f64>)]) -> Result<()> {
    for (name, v) in cell_fields {
        if v.len() != mesh.tets.len() {
            return Err(GeometryError::InvalidMesh(format!(
                "{}: cell field `{name}` has {} values for {} elements",
                path.display(),
                v.len(),
                mesh.tets.len()
            )));
        }
    }
    std::fs::write(path, vtu_string(mesh, cell_fields)).map_err(|e| io_err(path, e))
}

/// The VTU text (see [`write_vtu`]); fields must have one value per element.
pub fn vtu_string(mesh: &TetMesh, cell_fields: &[(&str, Vec<f64>)]) -> String {
    let mut s = String::with_capacity(80 * (mesh.nodes.len() + mesh.tets.len()));
    s.push_str("<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n<UnstructuredGrid>\n");
    let _ = writeln!(
        s,
        "<Piece NumberOfPoints=\"{}\" NumberOfCells=\"{}\">",
        mesh.nodes.len(),
        mesh.tets.len()
    );
    s.push_str(
        "<Points>\n<DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"ascii\">\n",
    );
    for p in &mesh.nodes {
        let _ = writeln!(s, "{:e} {:e} {:e}", p[0], p[1], p[2]);
    }
    s.push_str("</DataArray>\n</Points>\n<Cells>\n<DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">\n");
    for t in &mesh.tets {
        let _ = writeln!(s, "{} {} {} {}", t[0], t[1], t[2], t[3]);
    }
    s.push_str("</DataArray>\n<DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">\n");
    for i in 0..mesh.tets.len() {
        let _ = writeln!(s, "{}", 4 * (i + 1));
    }
    s.push_str("</DataArray>\n<DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">\n");
    for _ in &mesh.tets {
        s.push_str("10\n");
    }
    s.push_str("</DataArray>\n</Cells>\n<CellData>\n");
    for (name, v) in cell_fields {
        let _ = writeln!(
            s,
            "<DataArray type=\"Float64\" Name=\"{name}\" format=\"ascii\">"
        );
        for x in v {
            let _ = writeln!(s, "{x:e}");
        }
        s.push_str("</DataArray>\n");
    }
    s.push_str("</CellData>\n</Piece>\n</UnstructuredGrid>\n</VTKFile>\n");
    s
}
