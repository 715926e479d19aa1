//! `sensor_msgs`: point clouds (with encode/decode helpers) and compressed images.

use crate::serde_helpers::bytes;
use crate::std_msgs::Header;
use serde::{Deserialize, Serialize};

/// `sensor_msgs/PointField`: one field (channel) of a [`PointCloud2`] point.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq, Eq, Default, Hash)]
pub struct PointField {
    /// `string name`.
    pub name: String,
    /// `uint32 offset`: byte offset of the field from the start of the point.
    pub offset: u32,
    /// `uint8 datatype`: one of [`PointField::INT8`] ... [`PointField::FLOAT64`].
    pub datatype: u8,
    /// `uint32 count`: number of elements of the field.
    pub count: u32,
}

impl PointField {
    /// `uint8 INT8 = 1`.
    pub const INT8: u8 = 1;
    /// `uint8 UINT8 = 2`.
    pub const UINT8: u8 = 2;
    /// `uint8 INT16 = 3`.
    pub const INT16: u8 = 3;
    /// `uint8 UINT16 = 4`.
    pub const UINT16: u8 = 4;
    /// `uint8 INT32 = 5`.
    pub const INT32: u8 = 5;
    /// `uint8 UINT32 = 6`.
    pub const UINT32: u8 = 6;
    /// `uint8 FLOAT32 = 7`.
    pub const FLOAT32: u8 = 7;
    /// `uint8 FLOAT64 = 8`.
    pub const FLOAT64: u8 = 8;

    /// Size in bytes of one element of `datatype`, `None` for an unknown datatype.
    pub fn datatype_size(datatype: u8) -> Option<u32> {
        match datatype {
            Self::INT8 | Self::UINT8 => Some(1),
            Self::INT16 | Self::UINT16 => Some(2),
            Self::INT32 | Self::UINT32 | Self::FLOAT32 => Some(4),
            Self::FLOAT64 => Some(8),
            _ => None,
        }
    }
}

/// `sensor_msgs/PointCloud2`: a (possibly 2D) array of points with arbitrary fields.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq, Default)]
pub struct PointCloud2 {
    /// `std_msgs/Header header`.
    pub header: Header,
    /// `uint32 height` (1 for an unordered cloud).
    pub height: u32,
    /// `uint32 width` (points per row).
    pub width: u32,
    /// `PointField[] fields`.
    pub fields: Vec<PointField>,
    /// `bool is_bigendian`.
    pub is_bigendian: bool,
    /// `uint32 point_step`: bytes per point.
    pub point_step: u32,
    /// `uint32 row_step`: bytes per row.
    pub row_step: u32,
    /// `uint8[] data`: `row_step * height` bytes.
    #[serde(with = "bytes")]
    pub data: Vec<u8>,
    /// `bool is_dense`: true when no point is invalid (NaN / infinite).
    pub is_dense: bool,
}

/// `sensor_msgs/CompressedImage`: an encoded image (used for Marker textures).
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq, Eq, Default, Hash)]
pub struct CompressedImage {
    /// `std_msgs/Header header`.
    pub header: Header,
    /// `string format`, e.g. `"png"` or `"jpeg"`.
    pub format: String,
    /// `uint8[] data`.
    #[serde(with = "bytes")]
    pub data: Vec<u8>,
}

crate::ros_type!("sensor_msgs":
    PointField => "PointField",
    PointCloud2 => "PointCloud2",
    CompressedImage => "CompressedImage",
);

/// Why a [`PointCloud2`] could not be built or decoded.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum CloudError {
    /// A requested field is not among the cloud's fields.
    #[error("point cloud has no field named {0:?}")]
    MissingField(String),
    /// A requested field has a datatype other than FLOAT32 / FLOAT64.
    #[error(
        "field {name:?} has datatype {datatype}; only FLOAT32 (7) and FLOAT64 (8) are supported"
    )]
    UnsupportedDatatype {
        /// The field.
        name: String,
        /// Its `datatype`.
        datatype: u8,
    },
    /// A requested field has `count` > 1 (arrays per point are not supported).
    #[error("field {name:?} has count {count}; only scalar fields (count 0 or 1) are supported")]
    UnsupportedCount {
        /// The field.
        name: String,
        /// Its `count`.
        count: u32,
    },
    /// `is_bigendian` is set; only little-endian clouds are supported.
    #[error("big-endian point clouds are not supported")]
    BigEndian,
    /// A field (of known datatype) reaches past the end of the point.
    #[error(
        "field {name:?} (offset {offset}, {size} bytes) does not fit in point_step {point_step}"
    )]
    FieldOutOfPoint {
        /// The field.
        name: String,
        /// Its `offset`.
        offset: u32,
        /// Its size in bytes (`count` elements of its datatype).
        size: u64,
        /// The cloud's `point_step`.
        point_step: u32,
    },
    /// `point_step` is 0 although the cloud has points.
    #[error("point_step is 0 but the cloud has {0} points")]
    ZeroPointStep(u64),
    /// `row_step` is smaller than `width * point_step`.
    #[error("row_step {row_step} is smaller than width {width} * point_step {point_step}")]
    RowStep {
        /// The cloud's `row_step`.
        row_step: u32,
        /// The cloud's `width`.
        width: u32,
        /// The cloud's `point_step`.
        point_step: u32,
    },
    /// `data` is shorter than `row_step * height`.
    #[error("data has {actual} bytes, needs row_step * height = {expected}")]
    DataTooShort {
        /// Bytes needed.
        expected: u64,
        /// Bytes present.
        actual: usize,
    },
    /// A row passed to [`PointCloud2::from_points`] has the wrong number of values.
    #[error("row {row} has {len} values, expected one per field ({fields})")]
    RowLength {
        /// Index of the row.
        row: usize,
        /// Its length.
        len: usize,
        /// Number of fields.
        fields: usize,
    },
    /// The cloud is too large to address (a size overflowed).
    #[error("point cloud dimensions overflow")]
    TooLarge,
}

impl PointCloud2 {
    /// Builds an unordered cloud (`height` 1, `width` = number of rows) whose fields are
    /// `fields`, all FLOAT32 with count 1, packed in that order without padding
    /// (`point_step = 4 * fields.len()`, `row_step = point_step * width`), little-endian.
    /// Each row holds one value per field. `is_dense` is true unless some value is NaN
    /// or infinite.
    pub fn from_points(
        header: Header,
        fields: &[&str],
        rows: &[Vec<f32>],
    ) -> Result<Self, CloudError> {
        let point_step = u32::try_from(fields.len() * 4).map_err(|_| CloudError::TooLarge)?;
        let width = u32::try_from(rows.len()).map_err(|_| CloudError::TooLarge)?;
        let row_step = point_step.checked_mul(width).ok_or(CloudError::TooLarge)?;
        let mut data = Vec::with_capacity(row_step as usize);
        let mut is_dense = true;
        for (i, row) in rows.iter().enumerate() {
            if row.len() != fields.len() {
                return Err(CloudError::RowLength {
                    row: i,
                    len: row.len(),
                    fields: fields.len(),
                });
            }
            for v in row {
                is_dense &= v.is_finite();
                data.extend_from_slice(&v.to_le_bytes());
            }
        }
        let fields = fields
            .iter()
            .enumerate()
            .map(|(i, name)| PointField {
                name: (*name).to_owned(),
                offset: (i * 4) as u32,
                datatype: PointField::FLOAT32,
                count: 1,
            })
            .collect();
        Ok(Self {
            header,
            height: 1,
            width,
            fields,
            is_bigendian: false,
            point_step,
            row_step,
            data,
            is_dense,
        })
    }

    /// Number of points (`width * height`).
    pub fn len(&self) -> usize {
        self.width as usize * self.height as usize
    }

    /// True when the cloud has no points.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Reads the `wanted` fields of every point, in row-major order, one `Vec` per point
    /// holding the values in the order of `wanted` (FLOAT64 values are narrowed to f32).
    ///
    /// Fields may come in any order and at any offset, points may carry other fields
    /// (of any datatype) and padding, and rows may be padded (`row_step` larger than
    /// `width * point_step`); bytes after `row_step * height` are ignored. Non-finite
    /// values (NaN, infinities) are KEPT, so point `i` of the result is point `i` of
    /// the cloud; use [`PointCloud2::decode_finite`] to drop them.
    ///
    /// Errors: a wanted field missing, not FLOAT32/FLOAT64 or with count > 1; a
    /// big-endian cloud; any field of known datatype not fitting inside `point_step`;
    /// `point_step` 0 with points present; `row_step < width * point_step`; data
    /// shorter than `row_step * height`.
    pub fn decode(&self, wanted: &[&str]) -> Result<Vec<Vec<f32>>, CloudError> {
        if self.is_bigendian {
            return Err(CloudError::BigEndian);
        }
        // Every field of known size must fit inside a point.
        for f in &self.fields {
            if let Some(size) = PointField::datatype_size(f.datatype) {
                let size = size as u64 * f.count.max(1) as u64;
                if f.offset as u64 + size > self.point_step as u64 {
                    return Err(CloudError::FieldOutOfPoint {
                        name: f.name.clone(),
                        offset: f.offset,
                        size,
                        point_step: self.point_step,
                    });
                }
            }
        }
        // Resolve the wanted fields to (offset, is_f64).
        let mut readers = Vec::with_capacity(wanted.len());
        for name in wanted {
            let f = self
                .fields
                .iter()
                .find(|f| f.name == *name)
                .ok_or_else(|| CloudError::MissingField((*name).to_owned()))?;
            let is_f64 = match f.datatype {
                PointField::FLOAT32 => false,
                PointField::FLOAT64 => true,
                other => {
                    return Err(CloudError::UnsupportedDatatype {
                        name: f.name.clone(),
                        datatype: other,
                    })
                }
            };
            if f.count > 1 {
                return Err(CloudError::UnsupportedCount {
                    name: f.name.clone(),
                    count: f.count,
                });
            }
            readers.push((f.offset as usize, is_f64));
        }
        let n_points = self.width as u64 * self.height as u64;
        if n_points > 0 && self.point_step == 0 {
            return Err(CloudError::ZeroPointStep(n_points));
        }
        if (self.row_step as u64) < self.width as u64 * self.point_step as u64 {
            return Err(CloudError::RowStep {
                row_step: self.row_step,
                width: self.width,
                point_step: self.point_step,
            });
        }
        let expected = self.row_step as u64 * self.height as u64;
        if (self.data.len() as u64) < expected {
            return Err(CloudError::DataTooShort {
                expected,
                actual: self.data.len(),
            });
        }
        let n = usize::try_from(n_points).map_err(|_| CloudError::TooLarge)?;
        let mut out = Vec::with_capacity(n);
        for r in 0..self.height as usize {
            let row = &self.data[r * self.row_step as usize..];
            for c in 0..self.width as usize {
                let p = &row[c * self.point_step as usize..];
                out.push(
                    readers
                        .iter()
                        .map(|&(off, is_f64)| {
                            if is_f64 {
                                let mut b = [0u8; 8];
                                b.copy_from_slice(&p[off..off + 8]);
                                f64::from_le_bytes(b) as f32
                            } else {
                                let mut b = [0u8; 4];
                                b.copy_from_slice(&p[off..off + 4]);
                                f32::from_le_bytes(b)
                            }
                        })
                        .collect(),
                );
            }
        }
        Ok(out)
    }

    /// Like [`PointCloud2::decode`], but drops every point whose wanted values are not
    /// all finite (the usual meaning of an invalid point in a non-dense cloud).
    pub fn decode_finite(&self, wanted: &[&str]) -> Result<Vec<Vec<f32>>, CloudError> {
        let mut rows = self.decode(wanted)?;
        rows.retain(|r| r.iter().all(|v| v.is_finite()));
        Ok(rows)
    }
}

#[cfg(test)]
mod tests;
