//! The checkpoint file: `sim_core`'s checkpoint bytes behind a header that
//! lets a reader detect a damaged file instead of resuming from it.
//!
//! Layout (little-endian): the 8 magic bytes `SWEEPCK1`, the payload length
//! (u64), the SHA-256 of the payload (32 bytes), then the payload. A file
//! whose header, length or digest does not match is unusable: the point
//! restarts from scratch and the reason is reported (`launch` shows it and
//! stores it in the attempt's `warning`).

use sha2::{Digest, Sha256};

/// First bytes of every checkpoint file.
pub const MAGIC: &[u8; 8] = b"SWEEPCK1";
/// Header length: magic, length, digest.
pub const HEADER: usize = 8 + 8 + 32;

/// Why a checkpoint file cannot be used.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum CheckpointError {
    #[error("it has no sweep checkpoint header (written by an older sweep, or not a checkpoint)")]
    NoHeader,
    #[error("it is truncated: the header announces {expected} payload bytes, the file holds {found}")]
    Length { expected: u64, found: u64 },
    #[error("its checksum does not match (the file is damaged)")]
    Checksum,
}

/// The file content for `payload`.
pub fn frame(payload: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(HEADER + payload.len());
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(&Sha256::digest(payload));
    out.extend_from_slice(payload);
    out
}

/// The payload of a checkpoint file, after checking its length and digest.
pub fn unframe(file: &[u8]) -> Result<&[u8], CheckpointError> {
    if file.len() < HEADER || &file[..8] != MAGIC {
        return Err(CheckpointError::NoHeader);
    }
    let expected = u64::from_le_bytes(file[8..16].try_into().expect("8 bytes"));
    let payload = &file[HEADER..];
    if payload.len() as u64 != expected {
        return Err(CheckpointError::Length { expected, found: payload.len() as u64 });
    }
    if Sha256::digest(payload)[..] != file[16..HEADER] {
        return Err(CheckpointError::Checksum);
    }
    Ok(payload)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_flipped_bit_truncation_or_missing_header_is_detected() {
        let payload: Vec<u8> = (0..10_000u32).map(|i| (i * 7 % 251) as u8).collect();
        let file = frame(&payload);
        assert_eq!(unframe(&file).unwrap(), &payload[..]);
        for pos in [HEADER + 5_000, 20, file.len() - 1] {
            let mut bad = file.clone();
            bad[pos] ^= 0x10;
            assert_eq!(unframe(&bad), Err(CheckpointError::Checksum), "bit flipped at {pos}");
        }
        assert!(matches!(unframe(&file[..file.len() - 3]), Err(CheckpointError::Length { .. })));
        assert_eq!(unframe(&payload), Err(CheckpointError::NoHeader));
        assert_eq!(unframe(b""), Err(CheckpointError::NoHeader));
    }
}
