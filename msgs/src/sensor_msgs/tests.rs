use super::*;
use crate::builtin_interfaces::Time;

fn header() -> Header {
    Header::new("map", Time::new(5, 6))
}

fn field(name: &str, offset: u32, datatype: u8, count: u32) -> PointField {
    PointField {
        name: name.to_owned(),
        offset,
        datatype,
        count,
    }
}

/// A 2 x 2 cloud with fields out of order, a FLOAT64, a UINT8 and padding: per point
/// [0..8) f64 "y", [8] u8 "ring", [9..12) pad, [12..16) f32 "x", [16..20) f32 "z",
/// 20 bytes per point, rows padded to 48 bytes.
fn odd_cloud() -> PointCloud2 {
    let pts: [[f64; 3]; 4] = [
        [1.0, -2.0, 3.5],
        [4.25, 5.0, -6.0],
        [-7.5, 8.0, 9.0],
        [10.0, 11.0, -12.75],
    ];
    let mut data = Vec::new();
    for row in 0..2 {
        for col in 0..2 {
            let [x, y, z] = pts[row * 2 + col];
            data.extend_from_slice(&y.to_le_bytes());
            data.push(7 + col as u8);
            data.extend_from_slice(&[0xAA; 3]);
            data.extend_from_slice(&(x as f32).to_le_bytes());
            data.extend_from_slice(&(z as f32).to_le_bytes());
        }
        data.extend_from_slice(&[0xEE; 8]); // row padding
    }
    PointCloud2 {
        header: header(),
        height: 2,
        width: 2,
        fields: vec![
            field("z", 16, PointField::FLOAT32, 1),
            field("ring", 8, PointField::UINT8, 1),
            field("y", 0, PointField::FLOAT64, 1),
            field("x", 12, PointField::FLOAT32, 1),
        ],
        is_bigendian: false,
        point_step: 20,
        row_step: 48,
        data,
        is_dense: true,
    }
}

#[test]
fn from_points_layout_is_exact() {
    let c = PointCloud2::from_points(
        header(),
        &["x", "y", "z", "sigma", "hits"],
        &[
            vec![1.0, 2.0, -3.0, 0.5, 4.0],
            vec![-0.25, 0.0, 8.0, 1.5, 1.0],
        ],
    )
    .unwrap();
    assert_eq!(c.header, header());
    assert_eq!((c.height, c.width), (1, 2));
    assert_eq!((c.point_step, c.row_step), (20, 40));
    assert!(!c.is_bigendian);
    assert!(c.is_dense);
    let names: Vec<_> = c.fields.iter().map(|f| f.name.as_str()).collect();
    assert_eq!(names, ["x", "y", "z", "sigma", "hits"]);
    for (i, f) in c.fields.iter().enumerate() {
        assert_eq!((f.offset, f.datatype, f.count), (4 * i as u32, 7, 1));
    }
    let mut expect = Vec::new();
    for v in [1.0f32, 2.0, -3.0, 0.5, 4.0, -0.25, 0.0, 8.0, 1.5, 1.0] {
        expect.extend_from_slice(&v.to_le_bytes());
    }
    assert_eq!(c.data, expect);
    assert_eq!(&c.data[0..4], &[0x00, 0x00, 0x80, 0x3f]);
    assert_eq!(c.len(), 2);
}

#[test]
fn from_points_round_trips_and_reorders() {
    let rows = vec![vec![1.0, 2.0, 3.0], vec![-4.0, 5.5, -6.25]];
    let c = PointCloud2::from_points(header(), &["x", "y", "z"], &rows).unwrap();
    assert_eq!(c.decode(&["x", "y", "z"]).unwrap(), rows);
    assert_eq!(
        c.decode(&["z", "x"]).unwrap(),
        vec![vec![3.0, 1.0], vec![-6.25, -4.0]]
    );
    assert_eq!(c.decode(&[]).unwrap(), vec![Vec::<f32>::new(); 2]);
}

#[test]
fn from_points_rejects_ragged_rows() {
    let err =
        PointCloud2::from_points(header(), &["x", "y"], &[vec![1.0, 2.0], vec![3.0]]).unwrap_err();
    assert_eq!(
        err,
        CloudError::RowLength {
            row: 1,
            len: 1,
            fields: 2
        }
    );
}

#[test]
fn empty_cloud() {
    let c = PointCloud2::from_points(header(), &["x"], &[]).unwrap();
    assert_eq!((c.width, c.height, c.row_step, c.point_step), (0, 1, 0, 4));
    assert!(c.data.is_empty() && c.is_empty() && c.is_dense);
    assert_eq!(c.decode(&["x"]).unwrap(), Vec::<Vec<f32>>::new());
}

#[test]
fn decode_handles_offsets_f64_padding_and_rows() {
    let c = odd_cloud();
    assert_eq!(
        c.decode(&["x", "y", "z"]).unwrap(),
        vec![
            vec![1.0, -2.0, 3.5],
            vec![4.25, 5.0, -6.0],
            vec![-7.5, 8.0, 9.0],
            vec![10.0, 11.0, -12.75],
        ]
    );
    assert_eq!(
        c.decode(&["y"]).unwrap(),
        vec![vec![-2.0], vec![5.0], vec![8.0], vec![11.0]]
    );
    // Extra trailing bytes are ignored.
    let mut longer = c.clone();
    longer.data.extend_from_slice(&[1, 2, 3]);
    assert_eq!(longer.decode(&["x"]).unwrap(), c.decode(&["x"]).unwrap());
}

#[test]
fn nan_is_kept_by_decode_and_dropped_by_decode_finite() {
    let c = PointCloud2::from_points(
        header(),
        &["x", "y"],
        &[
            vec![1.0, 2.0],
            vec![f32::NAN, 3.0],
            vec![4.0, f32::INFINITY],
            vec![5.0, 6.0],
        ],
    )
    .unwrap();
    assert!(!c.is_dense);
    let all = c.decode(&["x", "y"]).unwrap();
    assert_eq!(all.len(), 4);
    assert!(all[1][0].is_nan());
    assert_eq!(all[1][1], 3.0);
    assert_eq!(all[2][1], f32::INFINITY);
    assert_eq!(
        c.decode_finite(&["x", "y"]).unwrap(),
        vec![vec![1.0, 2.0], vec![5.0, 6.0]]
    );
    // Only the wanted fields count.
    assert_eq!(
        c.decode_finite(&["y"]).unwrap(),
        vec![vec![2.0], vec![3.0], vec![6.0]]
    );
}

#[test]
fn rejects_missing_field() {
    assert_eq!(
        odd_cloud().decode(&["x", "intensity"]).unwrap_err(),
        CloudError::MissingField("intensity".into())
    );
}

#[test]
fn rejects_unsupported_datatype() {
    assert_eq!(
        odd_cloud().decode(&["ring"]).unwrap_err(),
        CloudError::UnsupportedDatatype {
            name: "ring".into(),
            datatype: PointField::UINT8
        }
    );
    let mut c = odd_cloud();
    c.fields[3].datatype = 0; // unknown datatype on a wanted field
    assert_eq!(
        c.decode(&["x"]).unwrap_err(),
        CloudError::UnsupportedDatatype {
            name: "x".into(),
            datatype: 0
        }
    );
    // ... but an unknown datatype on a field nobody wants is fine.
    assert!(c.decode(&["y", "z"]).is_ok());
}

#[test]
fn rejects_count_above_one() {
    let mut c = odd_cloud();
    c.fields[0].count = 2;
    c.point_step = 24;
    c.row_step = 48;
    assert_eq!(
        c.decode(&["z"]).unwrap_err(),
        CloudError::UnsupportedCount {
            name: "z".into(),
            count: 2
        }
    );
}

#[test]
fn rejects_big_endian() {
    let mut c = odd_cloud();
    c.is_bigendian = true;
    assert_eq!(c.decode(&["x"]).unwrap_err(), CloudError::BigEndian);
}

#[test]
fn rejects_point_step_smaller_than_fields() {
    let mut c = odd_cloud();
    c.point_step = 19; // "z" is at 16..20
    assert_eq!(
        c.decode(&["x"]).unwrap_err(),
        CloudError::FieldOutOfPoint {
            name: "z".into(),
            offset: 16,
            size: 4,
            point_step: 19
        }
    );
    let mut c = odd_cloud();
    c.fields[2].offset = 13; // f64 "y" at 13..21
    assert_eq!(
        c.decode(&["x"]).unwrap_err(),
        CloudError::FieldOutOfPoint {
            name: "y".into(),
            offset: 13,
            size: 8,
            point_step: 20
        }
    );
}

#[test]
fn rejects_zero_point_step() {
    let c = PointCloud2 {
        height: 1,
        width: 3,
        point_step: 0,
        row_step: 0,
        ..Default::default()
    };
    assert_eq!(c.decode(&[]).unwrap_err(), CloudError::ZeroPointStep(3));
}

#[test]
fn rejects_inconsistent_row_step() {
    let mut c = odd_cloud();
    c.row_step = 39; // < 2 * 20
    assert_eq!(
        c.decode(&["x"]).unwrap_err(),
        CloudError::RowStep {
            row_step: 39,
            width: 2,
            point_step: 20
        }
    );
}

#[test]
fn rejects_short_data() {
    let mut c = odd_cloud();
    c.data.pop();
    assert_eq!(
        c.decode(&["x"]).unwrap_err(),
        CloudError::DataTooShort {
            expected: 96,
            actual: 95
        }
    );
    let mut c = PointCloud2::from_points(header(), &["x", "y"], &[vec![1.0, 2.0]]).unwrap();
    c.width = 2;
    c.row_step = 16;
    assert_eq!(
        c.decode(&["x"]).unwrap_err(),
        CloudError::DataTooShort {
            expected: 16,
            actual: 8
        }
    );
}

#[test]
fn errors_have_clear_messages() {
    assert_eq!(
        CloudError::MissingField("sigma".into()).to_string(),
        "point cloud has no field named \"sigma\""
    );
    assert_eq!(
        CloudError::DataTooShort {
            expected: 16,
            actual: 8
        }
        .to_string(),
        "data has 8 bytes, needs row_step * height = 16"
    );
}
