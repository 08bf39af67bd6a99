//! A CSV time series, one row per output step, rewritten atomically after every row so that an
//! interrupted run leaves a complete file.

use crate::atomic::write_output;
use crate::OutputError;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Named columns (units in the names, e.g. `"peak_temperature_K"`) and their rows.
#[derive(Debug, Clone)]
pub struct TimeSeries {
    path: PathBuf,
    columns: Vec<String>,
    rows: Vec<Vec<f64>>,
}

impl TimeSeries {
    /// An empty series to be written at `path` with these column names.
    pub fn new(path: impl Into<PathBuf>, columns: &[&str]) -> Self {
        Self {
            path: path.into(),
            columns: columns.iter().map(|c| c.to_string()).collect(),
            rows: Vec::new(),
        }
    }
    /// Appends a row (one value per column) and rewrites the file.
    pub fn push(&mut self, row: &[f64]) -> Result<(), OutputError> {
        self.append(row)?;
        self.write()
    }
    /// Appends a row (one value per column) without writing the file (the caller writes it
    /// with [`write`](Self::write), e.g. at output steps, for series sampled more often).
    pub fn append(&mut self, row: &[f64]) -> Result<(), OutputError> {
        if row.len() != self.columns.len() {
            return Err(OutputError::LengthMismatch {
                field: "time-series row".into(),
                expected: self.columns.len(),
                found: row.len(),
            });
        }
        self.rows.push(row.to_vec());
        Ok(())
    }
    /// Writes the file (atomically) with the rows so far.
    pub fn write(&self) -> Result<(), OutputError> {
        write_output(&self.path, self.to_csv().as_bytes())
    }
    /// The rows so far.
    pub fn rows(&self) -> &[Vec<f64>] {
        &self.rows
    }
    /// Replaces the rows (a resumed run's rows from its checkpoint), checking their lengths;
    /// the file is written at the next [`push`](Self::push) or [`write`](Self::write).
    pub fn set_rows(&mut self, rows: Vec<Vec<f64>>) -> Result<(), OutputError> {
        if let Some(r) = rows.iter().find(|r| r.len() != self.columns.len()) {
            return Err(OutputError::LengthMismatch {
                field: "time-series row".into(),
                expected: self.columns.len(),
                found: r.len(),
            });
        }
        self.rows = rows;
        Ok(())
    }
    /// The CSV text: a header line, then one line per row (values in `{:e}` notation).
    pub fn to_csv(&self) -> String {
        let mut s = self.columns.join(",");
        s.push('\n');
        for r in &self.rows {
            let line: Vec<String> = r.iter().map(|v| format!("{v:e}")).collect();
            let _ = writeln!(s, "{}", line.join(","));
        }
        s
    }
    /// Column names.
    pub fn columns(&self) -> &[String] {
        &self.columns
    }
    /// Values of column `name`, or `None` if there is no such column.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let k = self.columns.iter().position(|c| c == name)?;
        Some(self.rows.iter().map(|r| r[k]).collect())
    }
    /// Number of rows.
    pub fn len(&self) -> usize {
        self.rows.len()
    }
    /// `true` before the first row.
    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }
    /// Where the CSV is written.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_are_written_and_checked() {
        let dir = std::env::temp_dir().join(format!("fsw-series-{}", std::process::id()));
        let mut ts = TimeSeries::new(dir.join("s.csv"), &["time_s", "peak_temperature_K"]);
        ts.push(&[0.0, 293.0]).unwrap();
        ts.push(&[0.1, 300.5]).unwrap();
        assert!(ts.push(&[1.0]).is_err());
        let text = std::fs::read_to_string(dir.join("s.csv")).unwrap();
        assert_eq!(text.lines().count(), 3);
        assert!(text.starts_with("time_s,peak_temperature_K\n"));
        assert_eq!(ts.column("peak_temperature_K").unwrap(), vec![293.0, 300.5]);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
