//! The serialized FMU state of `fmi2SerializeFMUstate`: a frame around a postcard payload
//! (postcard's wire format is specified at <https://postcard.jamesmunns.com/wire-format>).
//! With `g` the length of the GUID and `n` that of the payload:
//!
//! ```text
//! offset     bytes  field
//!      0         8  magic "VVSTATE\0"
//!      8         4  format version (u32, little-endian): 5 (1 and 2 were fixed layouts)
//!     12         4  g (u32)
//!     16         g  the GUID of the FMU that wrote it, ASCII (38 bytes)
//!   16+g         8  n (u64)
//!   24+g         n  the payload: the instance's session, postcard
//! 24+g+n         8  FNV-1a 64 of bytes 0 .. 24+g+n (u64)
//! ```
//!
//! Reading checks, in this order, the magic (foreign bytes), the version, the lengths
//! (truncation), the checksum (corruption), the GUID (a state of another FMU or of another
//! version of this one), then the payload: its decoding, and every value in it (the
//! model's `restore`).

use serde::{de::DeserializeOwned, Serialize};

pub const MAGIC: [u8; 8] = *b"VVSTATE\0";
pub const FORMAT_VERSION: u32 = 6;
/// Magic, version and GUID length: what must be there to know the rest of the layout.
const FIXED_HEAD: usize = 16;

/// FNV-1a, 64 bits (Fowler, Noll, Vo). Every step is a bijection of the running hash, so
/// a change of any single byte always changes the result.
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(*b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

pub fn write<T: Serialize>(state: &T, guid: &str) -> Vec<u8> {
    let payload = postcard::to_allocvec(state).expect("a state always serializes");
    let mut out = Vec::with_capacity(FIXED_HEAD + guid.len() + 16 + payload.len());
    out.extend_from_slice(&MAGIC);
    out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    out.extend_from_slice(&(guid.len() as u32).to_le_bytes());
    out.extend_from_slice(guid.as_bytes());
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(&payload);
    let sum = fnv1a64(&out);
    out.extend_from_slice(&sum.to_le_bytes());
    out
}

/// The payload's range within a serialized state, or what is wrong with the frame (a
/// phrase that follows "serializedState"). Zero bytes after the end are accepted: they are
/// the rest of a buffer larger than needed, which `fmi2SerializeFMUstate` zero-fills.
fn payload<'a>(bytes: &'a [u8], guid: &str) -> Result<&'a [u8], String> {
    let size = bytes.len();
    let truncated = |needed: usize| {
        format!("is truncated: {size} bytes, where a serialized state of this FMU has {needed}")
    };
    if size < MAGIC.len() {
        return Err(if MAGIC.starts_with(bytes) {
            truncated(MAGIC.len())
        } else {
            foreign()
        });
    }
    if bytes[..MAGIC.len()] != MAGIC {
        return Err(foreign());
    }
    if size < FIXED_HEAD {
        return Err(truncated(FIXED_HEAD));
    }
    let u32_at = |at: usize| u32::from_le_bytes(bytes[at..at + 4].try_into().expect("4"));
    let version = u32_at(8);
    if version != FORMAT_VERSION {
        return Err(format!(
            "has format version {version}; this FMU reads format version {FORMAT_VERSION}"
        ));
    }
    let g = u32_at(12) as usize;
    let payload_at = FIXED_HEAD + g + 8;
    if size < payload_at {
        return Err(truncated(payload_at));
    }
    let n = u64::from_le_bytes(bytes[FIXED_HEAD + g..payload_at].try_into().expect("8"));
    let total = usize::try_from(n)
        .ok()
        .and_then(|n| payload_at.checked_add(n)?.checked_add(8))
        .ok_or_else(|| format!("announces an impossible payload length of {n} bytes"))?;
    if size < total {
        return Err(truncated(total));
    }
    if let Some(k) = bytes[total..].iter().position(|b| *b != 0) {
        return Err(format!(
            "has {} bytes after its end at byte {total}, and byte {k} of them is not zero \
             padding (a wrong size, or two states run together?)",
            size - total
        ));
    }
    let sum_at = total - 8;
    let stored = u64::from_le_bytes(bytes[sum_at..total].try_into().expect("8"));
    let computed = fnv1a64(&bytes[..sum_at]);
    if stored != computed {
        return Err(format!(
            "is corrupted: its checksum is {stored:#018x}, but its bytes give {computed:#018x}"
        ));
    }
    let theirs = &bytes[FIXED_HEAD..FIXED_HEAD + g];
    if theirs != guid.as_bytes() {
        return Err(format!(
            "was written by the FMU with GUID \"{}\", not by this FMU (GUID \"{guid}\")",
            String::from_utf8_lossy(theirs).escape_default()
        ));
    }
    Ok(&bytes[payload_at..sum_at])
}

/// The value `bytes` hold, decoded but not yet checked, or what is wrong with them.
pub fn read<T: DeserializeOwned>(bytes: &[u8], guid: &str) -> Result<T, String> {
    let payload = payload(bytes, guid)?;
    match postcard::take_from_bytes::<T>(payload) {
        Ok((value, [])) => Ok(value),
        Ok((_, rest)) => Err(format!(
            "holds a bad value: {} byte(s) follow the end of the state",
            rest.len()
        )),
        Err(e) => Err(format!("holds a payload that does not decode: {e}")),
    }
}

fn foreign() -> String {
    format!(
        "is not a serialized state of this FMU: it does not start with the magic \"{}\" \
         (foreign bytes)",
        MAGIC.escape_ascii()
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv1a64_has_the_published_test_vectors() {
        // From the FNV reference (Fowler, Noll, Vo).
        assert_eq!(fnv1a64(b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(fnv1a64(b"a"), 0xaf63_dc4c_8601_ec8c);
        assert_eq!(fnv1a64(b"foobar"), 0x8594_4171_f739_67e8);
    }

    #[test]
    fn the_frame_round_trips_and_refuses_truncation_and_a_foreign_guid() {
        let guid = "{00000000-1111-2222-3333-444444444444}";
        let value = (1.5f64, Some(2u32), vec![3i32, -4]);
        let bytes = write(&value, guid);
        assert_eq!(
            read::<(f64, Option<u32>, Vec<i32>)>(&bytes, guid).unwrap(),
            value
        );
        let other = guid.replace('-', "_");
        assert!(read::<(f64, Option<u32>, Vec<i32>)>(&bytes, &other)
            .unwrap_err()
            .contains("was written by the FMU with GUID"));
        for n in 0..bytes.len() {
            assert!(read::<(f64, Option<u32>, Vec<i32>)>(&bytes[..n], guid)
                .unwrap_err()
                .starts_with("is truncated"));
        }
    }
}
