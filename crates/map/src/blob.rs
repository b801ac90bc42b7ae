//! The byte format of a stored descriptor.
//!
//! SIFT descriptors (OpenCV's) are whole numbers from 0 to 255 held in `f32`;
//! such a descriptor is stored as one byte per value, a quarter of the size.
//! Any other descriptor is stored as little-endian `f32`. The first byte says
//! which: [`TAG_U8`] or [`TAG_F32`].

use cataglyph_core::Descriptor;

/// Tag of a descriptor stored one byte per value.
pub const TAG_U8: u8 = 1;
/// Tag of a descriptor stored as little-endian `f32`.
pub const TAG_F32: u8 = 2;

/// The bytes of a descriptor (the smaller exact form).
pub fn encode(d: &Descriptor) -> Vec<u8> {
    let bytes_fit =
        d.0.iter()
            .all(|&v| v.fract() == 0.0 && (0.0..=255.0).contains(&v));
    let mut out = Vec::with_capacity(1 + d.0.len() * if bytes_fit { 1 } else { 4 });
    if bytes_fit {
        out.push(TAG_U8);
        out.extend(d.0.iter().map(|&v| v as u8));
    } else {
        out.push(TAG_F32);
        for v in &d.0 {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }
    out
}

/// The descriptor of stored bytes; an error message for an unknown tag, a
/// length that is not whole values, or a value that is not a finite number.
pub fn decode(bytes: &[u8]) -> Result<Descriptor, String> {
    match bytes.split_first() {
        Some((&TAG_U8, rest)) => Ok(Descriptor(rest.iter().map(|&b| f32::from(b)).collect())),
        Some((&TAG_F32, rest)) => {
            if rest.len() % 4 != 0 {
                return Err(format!(
                    "a descriptor of {} bytes is not whole f32 values",
                    rest.len()
                ));
            }
            let values: Vec<f32> = rest
                .chunks_exact(4)
                .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                .collect();
            if values.iter().all(|v| v.is_finite()) {
                Ok(Descriptor(values))
            } else {
                Err("a descriptor value is not a finite number".into())
            }
        }
        Some((tag, _)) => Err(format!("unknown descriptor format {tag}")),
        None => Err("an empty descriptor blob".into()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn sift_values_take_one_byte() {
        let d = Descriptor(vec![0.0, 17.0, 255.0]);
        let b = encode(&d);
        assert_eq!(b, vec![TAG_U8, 0, 17, 255]);
        assert_eq!(decode(&b).unwrap(), d);
        let f = Descriptor(vec![0.5, -3.0]);
        assert_eq!(encode(&f).len(), 9);
        assert_eq!(decode(&encode(&f)).unwrap(), f);
        assert!(decode(&[]).is_err());
        assert!(decode(&[9, 1, 2]).is_err());
        assert!(decode(&[TAG_F32, 1, 2, 3]).is_err());
        let mut nan = vec![TAG_F32];
        nan.extend_from_slice(&f32::NAN.to_le_bytes());
        assert!(decode(&nan).is_err());
    }

    proptest! {
        #[test]
        fn round_trip(values in proptest::collection::vec(-1e6f32..1e6, 0..200), ints in proptest::collection::vec(0u8..=255, 0..200)) {
            let d = Descriptor(values);
            prop_assert_eq!(decode(&encode(&d)).unwrap(), d);
            let s = Descriptor(ints.iter().map(|&v| f32::from(v)).collect());
            prop_assert_eq!(encode(&s).len(), 1 + ints.len());
            prop_assert_eq!(decode(&encode(&s)).unwrap(), s);
        }

        #[test]
        fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..300)) {
            let _ = decode(&bytes);
        }
    }
}
