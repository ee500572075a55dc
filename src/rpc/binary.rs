//! Arrays inside JSON messages: little-endian f32 as standard base64, the encoding both
//! protocols (models and planners) use when a server announces `binary`, and the protocol
//! version both handshakes carry.
//!
//! Use these rather than ad-hoc encoders so every server sees the same bytes as Python's
//! `base64.b64encode(array.astype("<f4").tobytes())`.

use base64::engine::general_purpose::{GeneralPurpose, GeneralPurposeConfig, STANDARD};
use base64::{DecodeError, Engine as _, alphabet};

/// The protocol version graspbed speaks, in the models' and the planners' handshakes.
pub const PROTOCOL_VERSION: u32 = 1;

/// Little-endian bytes of `values`, base64-encoded.
pub fn encode_f32(values: &[f32]) -> String {
    let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
    encode_base64(&bytes)
}

/// `bytes` read as little-endian f32; a length that is not a multiple of 4 is an error.
pub fn decode_f32(bytes: &[u8]) -> Result<Vec<f32>, String> {
    if !bytes.len().is_multiple_of(4) {
        return Err(format!(
            "{} bytes is not a whole number of f32 (4 bytes each)",
            bytes.len()
        ));
    }
    Ok(bytes
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect())
}

/// Standard base64 (RFC 4648, `+/`, `=` padding), as Python's `base64.b64encode` writes it.
pub fn encode_base64(bytes: &[u8]) -> String {
    STANDARD.encode(bytes)
}

/// The standard alphabet with padding required, decoding like Python's `base64.b64decode`:
/// bits past the end of the data in the last character are ignored, not an error (the
/// crate's STANDARD engine refuses them; this protocol always accepted them).
const DECODER: GeneralPurpose = GeneralPurpose::new(
    &alphabet::STANDARD,
    GeneralPurposeConfig::new().with_decode_allow_trailing_bits(true),
);

/// Decodes standard padded base64; the error names the first thing wrong and where.
pub fn decode_base64(text: &str) -> Result<Vec<u8>, String> {
    let len = text.len();
    if !len.is_multiple_of(4) {
        return Err(format!("its length {len} is not a multiple of 4"));
    }
    // The decoder names the first byte it refuses; the message says what is wrong with its
    // group of four: `=` padding anywhere but at the end of the text (or more than two),
    // else a character outside the alphabet.
    let padding = |group: usize| {
        let at = group * 4;
        format!("misplaced `=` padding in characters {at}..{}", at + 4)
    };
    let misplaced_padding = |group: usize| {
        let quad = text
            .as_bytes()
            .get(group * 4..group * 4 + 4)
            .unwrap_or_default();
        let pad = quad.iter().rev().take_while(|&&c| c == b'=').count();
        pad > 2 || (pad > 0 && (group + 1) * 4 != len)
    };
    DECODER.decode(text).map_err(|e| match e {
        DecodeError::InvalidByte(offset, _) | DecodeError::InvalidLastSymbol { offset, .. }
            if misplaced_padding(offset / 4) =>
        {
            padding(offset / 4)
        }
        DecodeError::InvalidByte(offset, byte)
        | DecodeError::InvalidLastSymbol {
            offset,
            symbol: byte,
            ..
        } => format!(
            "character {:?} at offset {offset} is not in the base64 alphabet",
            char::from(byte)
        ),
        DecodeError::InvalidLength(_) | DecodeError::InvalidPadding => {
            padding(len.saturating_sub(1) / 4)
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_round_trips_and_matches_the_rfc_vectors() {
        // RFC 4648 section 10.
        for (plain, coded) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(encode_base64(plain.as_bytes()), coded);
            assert_eq!(decode_base64(coded).unwrap(), plain.as_bytes());
        }
        let all: Vec<u8> = (0..=255).collect();
        assert_eq!(decode_base64(&encode_base64(&all)).unwrap(), all);
        let values = [0.0f32, -1.5, 1e-7, f32::MAX, 0.25];
        assert_eq!(
            decode_f32(&decode_base64(&encode_f32(&values)).unwrap()).unwrap(),
            values
        );
        // 1.0f32 is 00 00 80 3f little-endian.
        assert_eq!(encode_f32(&[1.0]), "AACAPw==");
        // Bits past the end of the data are ignored, as Python's b64decode ignores them.
        assert_eq!(decode_base64("Zh==").unwrap(), b"f");
    }

    #[test]
    fn bad_base64_and_byte_counts_are_named() {
        assert!(decode_base64("Zm9").unwrap_err().contains("multiple of 4"));
        assert!(
            decode_base64("Zm!v")
                .unwrap_err()
                .contains("'!' at offset 2")
        );
        assert!(decode_base64("Zg==Zm9v").unwrap_err().contains("padding"));
        assert!(decode_base64("Z===").unwrap_err().contains("padding"));
        assert!(
            decode_base64("Zg=a")
                .unwrap_err()
                .contains("'=' at offset 2 is not in the base64 alphabet")
        );
        assert!(decode_f32(&[0, 0, 128]).unwrap_err().contains("3 bytes"));
    }
}
