//! PNG pieces shared by the tests that build hostile PNG files: chunk CRCs, a deflate bomb,
//! and a generator of ancillary chunks (colour profile, text, EXIF).

#![allow(dead_code)]

/// CRC-32 (PNG's) of `bytes`, continuing from `c` (start with `0xffff_ffff`, finish with `!`).
pub fn crc_update(mut c: u32, bytes: &[u8]) -> u32 {
    for &b in bytes {
        c ^= u32::from(b);
        for _ in 0..8 {
            c = if c & 1 != 0 {
                0xedb8_8320 ^ (c >> 1)
            } else {
                c >> 1
            };
        }
    }
    c
}

/// A zlib stream that inflates to `n` zero bytes (`n - 1` a multiple of 258), 13 bits per 258
/// bytes: one fixed-Huffman block of a literal 0, then matches of length 258 at distance 1
/// (RFC 1951 3.2.6).
pub fn zlib_zeros(n: usize) -> Vec<u8> {
    assert_eq!((n - 1) % 258, 0);
    let mut out = vec![0x78, 0x01];
    let (mut acc, mut bits) = (0u64, 0u32);
    let mut put = |out: &mut Vec<u8>, value: u64, count: u32| {
        acc |= value << bits;
        bits += count;
        while bits >= 8 {
            out.push(acc as u8);
            acc >>= 8;
            bits -= 8;
        }
    };
    // Huffman codes go most significant bit first: reversed into the LSB-first stream.
    let code = |c: u64, len: u32| c.reverse_bits() >> (64 - len);
    put(&mut out, 0b011, 3); // BFINAL = 1, BTYPE = 01 (fixed codes)
    put(&mut out, code(0x30, 8), 8); // literal 0
    for _ in 0..(n - 1) / 258 {
        put(&mut out, code(0b1100_0101, 8), 8); // length code 285: 258 bytes
        put(&mut out, 0, 5); // distance code 0: 1 byte back
    }
    put(&mut out, 0, 7); // end of block
    put(&mut out, 0, 7); // pads to a byte boundary
    // Adler-32 of n zeros: a = 1, b = n (mod 65521).
    let adler = (((n % 65521) as u32) << 16) | 1;
    out.extend_from_slice(&adler.to_be_bytes());
    out
}

/// `png` with the chunk `kind` holding `data` inserted right after its header (IHDR).
pub fn with_chunk(png: &[u8], kind: &[u8; 4], data: &[u8]) -> Vec<u8> {
    let mut chunk = (data.len() as u32).to_be_bytes().to_vec();
    chunk.extend_from_slice(kind);
    chunk.extend_from_slice(data);
    let c = !crc_update(crc_update(0xffff_ffff, kind), data);
    chunk.extend_from_slice(&c.to_be_bytes());
    let mut out = png.to_vec();
    // After the signature (8 bytes) and IHDR (25 bytes).
    out.splice(33..33, chunk);
    out
}

/// The data of an ancillary chunk of `kind` whose payload is `zlib` (a compressed stream) for
/// the compressed kinds, or `plain` bytes for the others.
pub fn ancillary(kind: &[u8; 4], zlib: &[u8], plain: &[u8]) -> Vec<u8> {
    let head: &[u8] = match kind {
        b"iCCP" => b"icc\0\0",
        b"zTXt" => b"Comment\0\0",
        b"iTXt" => b"Comment\0\x01\0en\0\0",
        b"tEXt" => b"Comment\0",
        _ => b"MM\0\x2a",
    };
    let body = if matches!(kind, b"iCCP" | b"zTXt" | b"iTXt") {
        zlib
    } else {
        plain
    };
    [head, body].concat()
}

/// The ancillary chunk kinds the PNG decoder allocates for.
pub const KINDS: [&[u8; 4]; 5] = [b"iCCP", b"zTXt", b"iTXt", b"tEXt", b"eXIf"];

/// PNG files made from `png` with ancillary chunks: each kind small, each kind as a bomb
/// (inflating to `bomb_bytes`, or stored at that size for the stored kinds), and all kinds at
/// once.
pub fn ancillary_corpus(png: &[u8], bomb_bytes: usize) -> Vec<Vec<u8>> {
    let small_zlib = zlib_zeros(1 + 258 * 4);
    let n = 1 + 258 * (bomb_bytes / 258);
    let bomb = zlib_zeros(n);
    let stored = vec![b'x'; bomb_bytes];
    let mut out = Vec::new();
    let mut all = png.to_vec();
    for kind in KINDS {
        out.push(with_chunk(
            png,
            kind,
            &ancillary(kind, &small_zlib, b"hello"),
        ));
        out.push(with_chunk(png, kind, &ancillary(kind, &bomb, &stored)));
        all = with_chunk(&all, kind, &ancillary(kind, &small_zlib, b"hello"));
    }
    out.push(all);
    out
}
