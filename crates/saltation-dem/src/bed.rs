//! Bed files (CSV of diameters and positions) and bed preparation.

use std::io::{BufRead, Write};
use std::path::Path;

use glam::DVec3;

use crate::DemError;

/// A packing read from (or written to) a bed CSV file.
///
/// Format: `#` comment lines (the header may state the box as
/// `x in [0, LX)` and `z in [0, LZ)`), then a `diameter,x,y,z` header line,
/// then one sphere per line in SI units.
///
/// ```
/// use saltation_dem::BedFile;
/// let text = "# Box: x in [0, 0.01) periodic, z in [0, 0.002) periodic\ndiameter,x,y,z\n0.0002,0.001,0.0001,0.001\n";
/// let bed = BedFile::read(text.as_bytes())?;
/// assert_eq!(bed.diameters.len(), 1);
/// assert_eq!(bed.lx, Some(0.01));
/// # Ok::<(), saltation_dem::DemError>(())
/// ```
#[derive(Debug, Clone, PartialEq, Default)]
pub struct BedFile {
    /// Sphere diameters (m).
    pub diameters: Vec<f64>,
    /// Centre positions (m).
    pub positions: Vec<DVec3>,
    /// Periodic x length from the header, if stated.
    pub lx: Option<f64>,
    /// Periodic z length from the header, if stated.
    pub lz: Option<f64>,
    /// The comment lines (without the leading `#`).
    pub comments: Vec<String>,
}

fn box_side(comments: &str, axis: char) -> Option<f64> {
    let key = format!("{axis} in [0,");
    let start = comments.find(&key)? + key.len();
    let rest = &comments[start..];
    let end = rest.find(')')?;
    rest[..end].trim().parse().ok()
}

impl BedFile {
    /// Reads a bed CSV.
    pub fn read(reader: impl std::io::Read) -> Result<Self, DemError> {
        let mut bed = BedFile::default();
        let mut header_seen = false;
        for (ln, line) in std::io::BufReader::new(reader).lines().enumerate() {
            let line = line?;
            let t = line.trim();
            if t.is_empty() {
                continue;
            }
            if let Some(c) = t.strip_prefix('#') {
                bed.comments.push(c.trim().to_string());
                continue;
            }
            if !header_seen {
                if t.replace(' ', "") != "diameter,x,y,z" {
                    return Err(DemError::BadFormat(format!(
                        "line {}: expected header `diameter,x,y,z`",
                        ln + 1
                    )));
                }
                header_seen = true;
                continue;
            }
            let mut v = [0.0f64; 4];
            let mut k = 0;
            for field in t.split(',') {
                if k == 4 {
                    return Err(DemError::BadFormat(format!(
                        "line {}: more than 4 fields",
                        ln + 1
                    )));
                }
                v[k] = field.trim().parse().map_err(|_| {
                    DemError::BadFormat(format!("line {}: bad number `{field}`", ln + 1))
                })?;
                k += 1;
            }
            if k != 4 || !v.iter().all(|x| x.is_finite()) || v[0] <= 0.0 {
                return Err(DemError::BadFormat(format!(
                    "line {}: need 4 finite fields, diameter > 0",
                    ln + 1
                )));
            }
            bed.diameters.push(v[0]);
            bed.positions.push(DVec3::new(v[1], v[2], v[3]));
        }
        if !header_seen {
            return Err(DemError::BadFormat(
                "missing header `diameter,x,y,z`".into(),
            ));
        }
        let all = bed.comments.join(" ");
        bed.lx = box_side(&all, 'x');
        bed.lz = box_side(&all, 'z');
        Ok(bed)
    }

    /// Reads a bed CSV file.
    pub fn read_path(path: impl AsRef<Path>) -> Result<Self, DemError> {
        Self::read(std::fs::File::open(path)?)
    }

    /// Writes the bed as CSV (comments first, then the header and one sphere per line).
    pub fn write(&self, mut w: impl Write) -> Result<(), DemError> {
        for c in &self.comments {
            writeln!(w, "# {c}")?;
        }
        writeln!(w, "diameter,x,y,z")?;
        for (d, p) in self.diameters.iter().zip(&self.positions) {
            writeln!(w, "{d:e},{:e},{:e},{:e}", p.x, p.y, p.z)?;
        }
        Ok(())
    }
}
