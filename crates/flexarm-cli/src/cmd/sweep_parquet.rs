//! The results of `flexarm sweep` as a Parquet file (`-o results.parquet`): the
//! columns and the `flexarm.*` file metadata that the Python API's
//! `SweepResult.write_parquet` writes, so that `flexarm.read_sweep`, pyarrow,
//! pandas and polars read either file the same way (docs/sweeps.md).
//!
//! Written with the parquet crate's column writers (no Arrow layer): one row group,
//! zstd pages, nullable columns (a run that failed has no settling time, a run
//! that succeeded no error).

use parquet::basic::{Compression, LogicalType, Repetition, Type as PhysicalType, ZstdLevel};
use parquet::data_type::{BoolType, ByteArray, ByteArrayType, DoubleType, Int64Type};
use parquet::errors::ParquetError;
use parquet::file::metadata::KeyValue;
use parquet::file::properties::WriterProperties;
use parquet::file::writer::SerializedFileWriter;
use parquet::schema::types::Type;
use std::fs::File;
use std::path::Path;
use std::sync::Arc;

/// One column's values, a `None` for a null.
pub enum Values {
    Int(Vec<Option<i64>>),
    Float(Vec<Option<f64>>),
    Bool(Vec<Option<bool>>),
    Text(Vec<Option<String>>),
}

impl Values {
    fn physical(&self) -> PhysicalType {
        match self {
            Values::Int(_) => PhysicalType::INT64,
            Values::Float(_) => PhysicalType::DOUBLE,
            Values::Bool(_) => PhysicalType::BOOLEAN,
            Values::Text(_) => PhysicalType::BYTE_ARRAY,
        }
    }
}

/// The definition levels of a nullable column (1: a value, 0: null) and its values.
fn split<T: Clone>(v: &[Option<T>]) -> (Vec<T>, Vec<i16>) {
    let levels = v.iter().map(|x| i16::from(x.is_some())).collect();
    (v.iter().flatten().cloned().collect(), levels)
}

/// Writes `columns` (name, values; all of one length) with the key-value
/// `metadata` to `path`.
pub fn write(path: &Path, columns: &[(String, Values)], metadata: &[(&str, String)]) -> Result<(), ParquetError> {
    let fields = columns
        .iter()
        .map(|(name, values)| {
            let b = Type::primitive_type_builder(name, values.physical()).with_repetition(Repetition::OPTIONAL);
            let b = if let Values::Text(_) = values { b.with_logical_type(Some(LogicalType::String)) } else { b };
            b.build().map(Arc::new)
        })
        .collect::<Result<Vec<_>, _>>()?;
    let schema = Arc::new(Type::group_type_builder("schema").with_fields(fields).build()?);
    let props = WriterProperties::builder()
        .set_compression(Compression::ZSTD(ZstdLevel::try_new(3)?))
        .set_created_by(format!("flexarm {}", env!("CARGO_PKG_VERSION")))
        .set_key_value_metadata(Some(
            metadata.iter().map(|(k, v)| KeyValue::new((*k).to_string(), v.clone())).collect(),
        ))
        .build();
    let file = File::create(path).map_err(|e| ParquetError::External(Box::new(e)))?;
    let mut writer = SerializedFileWriter::new(file, schema, Arc::new(props))?;
    let mut group = writer.next_row_group()?;
    for (_, values) in columns {
        let mut col =
            group.next_column()?.ok_or_else(|| ParquetError::General("fewer columns than the schema".into()))?;
        match values {
            Values::Int(v) => {
                let (x, d) = split(v);
                col.typed::<Int64Type>().write_batch(&x, Some(&d), None)?;
            }
            Values::Float(v) => {
                let (x, d) = split(v);
                col.typed::<DoubleType>().write_batch(&x, Some(&d), None)?;
            }
            Values::Bool(v) => {
                let (x, d) = split(v);
                col.typed::<BoolType>().write_batch(&x, Some(&d), None)?;
            }
            Values::Text(v) => {
                let (x, d) = split(v);
                let x: Vec<ByteArray> = x.iter().map(|s| ByteArray::from(s.as_str())).collect();
                col.typed::<ByteArrayType>().write_batch(&x, Some(&d), None)?;
            }
        }
        col.close()?;
    }
    group.close()?;
    writer.close()?;
    Ok(())
}
