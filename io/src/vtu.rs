//! VTK XML unstructured grids (`.vtu`), the format ParaView reads for meshes, particles and networks.
//!
//! Arrays are stored inline as base64 "binary" data with a 64-bit byte-count header
//! (`header_type="UInt64"`), little-endian, which every VTK >= 6 reader accepts.

use std::fmt::Write as _;
use std::path::Path;

use base64::Engine as _;
use base64::engine::general_purpose::STANDARD;

use crate::Error;
use crate::pvd::xml_escape;

/// VTK cell type codes (vtkCellType.h).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CellType {
    Vertex = 1,
    Line = 3,
    Triangle = 5,
    Polygon = 7,
    Tetra = 10,
    Wedge = 13,
}

enum Values {
    F64(Vec<f64>),
    I64(Vec<i64>),
}

struct DataArray {
    name: String,
    components: usize,
    values: Values,
}

/// An unstructured grid being assembled: points, cells, and named point and cell data arrays.
#[derive(Default)]
pub struct UnstructuredGrid {
    points: Vec<f64>,
    connectivity: Vec<i64>,
    offsets: Vec<i64>,
    types: Vec<u8>,
    point_data: Vec<DataArray>,
    cell_data: Vec<DataArray>,
}

impl UnstructuredGrid {
    /// An empty grid.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds a point; returns its index.
    pub fn add_point(&mut self, p: [f64; 3]) -> u64 {
        self.points.extend_from_slice(&p);
        (self.points.len() / 3 - 1) as u64
    }

    /// Adds points; returns the index of the first one.
    pub fn add_points(&mut self, p: &[[f64; 3]]) -> u64 {
        let first = (self.points.len() / 3) as u64;
        for q in p {
            self.points.extend_from_slice(q);
        }
        first
    }

    /// Adds a cell of type `ty` over the given point indices.
    pub fn add_cell(&mut self, ty: CellType, nodes: &[u64]) {
        self.connectivity.extend(nodes.iter().map(|&n| n as i64));
        self.offsets.push(self.connectivity.len() as i64);
        self.types.push(ty as u8);
    }

    /// Number of points.
    pub fn n_points(&self) -> usize {
        self.points.len() / 3
    }

    /// Number of cells.
    pub fn n_cells(&self) -> usize {
        self.types.len()
    }

    /// A floating-point array with `components` values per point (`values.len() == n_points * components`).
    pub fn point_data(&mut self, name: &str, components: usize, values: Vec<f64>) {
        self.point_data.push(DataArray {
            name: name.into(),
            components,
            values: Values::F64(values),
        });
    }

    /// A floating-point array with `components` values per cell (`values.len() == n_cells * components`).
    pub fn cell_data(&mut self, name: &str, components: usize, values: Vec<f64>) {
        self.cell_data.push(DataArray {
            name: name.into(),
            components,
            values: Values::F64(values),
        });
    }

    /// An integer array with one value per point.
    pub fn point_data_i64(&mut self, name: &str, values: Vec<i64>) {
        self.point_data.push(DataArray {
            name: name.into(),
            components: 1,
            values: Values::I64(values),
        });
    }

    /// An integer array with one value per cell.
    pub fn cell_data_i64(&mut self, name: &str, values: Vec<i64>) {
        self.cell_data.push(DataArray {
            name: name.into(),
            components: 1,
            values: Values::I64(values),
        });
    }

    /// Writes the grid to `path` atomically. Fails, naming the array, if an array's length does not
    /// match the number of points or cells.
    pub fn write(&self, path: &Path) -> Result<(), Error> {
        let xml = self.to_xml().map_err(|message| Error::Invalid {
            path: path.to_path_buf(),
            message,
        })?;
        crate::write_atomic(path, xml.as_bytes()).map_err(|e| Error::io(path, e))
    }

    fn to_xml(&self) -> Result<String, String> {
        let (np, nc) = (self.n_points(), self.n_cells());
        let mut x = String::with_capacity(64 + self.points.len() * 12);
        x.push_str("<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n<UnstructuredGrid>\n");
        let _ = writeln!(x, "<Piece NumberOfPoints=\"{np}\" NumberOfCells=\"{nc}\">");
        x.push_str("<PointData>\n");
        for a in &self.point_data {
            write_array(&mut x, a, np)?;
        }
        x.push_str("</PointData>\n<CellData>\n");
        for a in &self.cell_data {
            write_array(&mut x, a, nc)?;
        }
        x.push_str("</CellData>\n<Points>\n");
        write_raw(&mut x, "Points", "Float64", 3, &f64_bytes(&self.points));
        x.push_str("</Points>\n<Cells>\n");
        write_raw(
            &mut x,
            "connectivity",
            "Int64",
            1,
            &i64_bytes(&self.connectivity),
        );
        write_raw(&mut x, "offsets", "Int64", 1, &i64_bytes(&self.offsets));
        write_raw(&mut x, "types", "UInt8", 1, &self.types);
        x.push_str("</Cells>\n</Piece>\n</UnstructuredGrid>\n</VTKFile>\n");
        Ok(x)
    }
}

fn write_array(x: &mut String, a: &DataArray, n: usize) -> Result<(), String> {
    let (len, bytes, ty) = match &a.values {
        Values::F64(v) => (v.len(), f64_bytes(v), "Float64"),
        Values::I64(v) => (v.len(), i64_bytes(v), "Int64"),
    };
    if a.components == 0 || len != n * a.components {
        return Err(format!(
            "data array '{}' has {len} values, expected {n} x {} components",
            a.name, a.components
        ));
    }
    write_raw(x, &a.name, ty, a.components, &bytes);
    Ok(())
}

fn write_raw(x: &mut String, name: &str, ty: &str, components: usize, bytes: &[u8]) {
    let mut block = Vec::with_capacity(8 + bytes.len());
    block.extend_from_slice(&(bytes.len() as u64).to_le_bytes());
    block.extend_from_slice(bytes);
    let _ = write!(
        x,
        "<DataArray type=\"{ty}\" Name=\"{}\" NumberOfComponents=\"{components}\" format=\"binary\">",
        xml_escape(name)
    );
    x.push_str(&STANDARD.encode(&block));
    x.push_str("</DataArray>\n");
}

fn f64_bytes(v: &[f64]) -> Vec<u8> {
    v.iter().flat_map(|f| f.to_le_bytes()).collect()
}

fn i64_bytes(v: &[i64]) -> Vec<u8> {
    v.iter().flat_map(|f| f.to_le_bytes()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Decodes the base64 payload of the named array back to bytes (after the 8-byte size header).
    fn array_bytes(xml: &str, name: &str) -> Vec<u8> {
        let tag = format!("Name=\"{name}\"");
        let start = xml.find(&tag).unwrap();
        let body_start = start + xml[start..].find('>').unwrap() + 1;
        let body_end = body_start + xml[body_start..].find('<').unwrap();
        let raw = STANDARD.decode(&xml[body_start..body_end]).unwrap();
        let n = u64::from_le_bytes(raw[..8].try_into().unwrap()) as usize;
        assert_eq!(n, raw.len() - 8);
        raw[8..].to_vec()
    }

    #[test]
    fn tetra_round_trips_through_base64() {
        let mut g = UnstructuredGrid::new();
        g.add_points(&[
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
        ]);
        g.add_cell(CellType::Tetra, &[0, 1, 2, 3]);
        g.cell_data("volume", 1, vec![1.0 / 6.0]);
        g.point_data_i64("id", vec![0, 1, 2, 3]);
        let xml = g.to_xml().unwrap();
        assert!(xml.contains("NumberOfPoints=\"4\" NumberOfCells=\"1\""));
        let vol = array_bytes(&xml, "volume");
        assert_eq!(f64::from_le_bytes(vol[..8].try_into().unwrap()), 1.0 / 6.0);
        assert_eq!(array_bytes(&xml, "types"), vec![10]);
        assert_eq!(array_bytes(&xml, "offsets"), 4i64.to_le_bytes().to_vec());
    }

    #[test]
    fn wrong_array_length_is_an_error_naming_the_array() {
        let mut g = UnstructuredGrid::new();
        g.add_point([0.0; 3]);
        g.point_data("u", 3, vec![0.0; 2]);
        let dir = tempfile::tempdir().unwrap();
        let err = g.write(&dir.path().join("x.vtu")).unwrap_err().to_string();
        assert!(err.contains("'u'"), "{err}");
    }
}
