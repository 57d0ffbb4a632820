//! CSV output of numbers: a header, then rows of `f64` in their shortest exact form; a
//! non-finite value is refused, so no table carries one.

use anyhow::{Result, bail};
use std::io::Write;

/// A CSV writer of `f64` records into a staged file; numbers in their shortest exact form.
pub struct CsvSink<W: Write> {
    writer: csv::Writer<W>,
}

impl<W: Write> CsvSink<W> {
    /// Starts a CSV with the given header.
    pub fn new(inner: W, header: &[String]) -> Result<Self> {
        let mut writer = csv::WriterBuilder::new().has_headers(false).from_writer(inner);
        writer.write_record(header)?;
        Ok(Self { writer })
    }

    /// Writes one record of numbers (shortest representation that reads back exactly); a NaN
    /// or infinite value is refused, so no file carries one.
    pub fn row(&mut self, values: &[f64]) -> Result<()> {
        if let Some(value) = values.iter().find(|v| !v.is_finite()) {
            bail!(
                "refusing to write a row with the non-finite value {value}: the inputs are outside what the model can compute"
            );
        }
        self.writer.serialize(values)?;
        Ok(())
    }

    /// Flushes the CSV writer and the writer beneath it.
    pub fn finish(self) -> Result<()> {
        let mut inner = self.writer.into_inner().map_err(|e| anyhow::anyhow!("{}", e.error()))?;
        inner.flush()?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_numbers_round_trip() {
        let mut bytes = Vec::new();
        let mut sink = CsvSink::new(&mut bytes, &["a".to_string(), "b".to_string()]).unwrap();
        sink.row(&[0.1, 1.0 / 3.0]).unwrap();
        sink.row(&[-2.5e-20, 12345.0]).unwrap();
        sink.finish().unwrap();
        let text = String::from_utf8(bytes).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0], "a,b");
        assert_eq!(lines[1], "0.1,0.3333333333333333");
        let values: Vec<f64> = lines[2].split(',').map(|v| v.parse().unwrap()).collect();
        assert_eq!(values, vec![-2.5e-20, 12345.0]);
    }
}
