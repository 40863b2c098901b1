//! Fixed-size arrays read with their length checked: serde's own `[f64; N]` ignores elements
//! past the N-th (`position = [0, 0, 0.35, 1]` would pass as `[0, 0, 0.35]`).

use serde::de::{self, Deserialize, Deserializer, SeqAccess, Visitor};
use std::fmt;

/// `[f64; N]` that refuses any other number of elements.
struct Exact<const N: usize>([f64; N]);

impl<'de, const N: usize> Deserialize<'de> for Exact<N> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V<const N: usize>;
        impl<'de, const N: usize> Visitor<'de> for V<N> {
            type Value = Exact<N>;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                write!(f, "an array of exactly {N} numbers")
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Exact<N>, A::Error> {
                let mut out = [0.0; N];
                let mut count = 0usize;
                while let Some(x) = seq.next_element::<f64>()? {
                    if let Some(slot) = out.get_mut(count) {
                        *slot = x;
                    }
                    count += 1;
                }
                if count != N {
                    return Err(de::Error::invalid_length(count, &self));
                }
                Ok(Exact(out))
            }
        }
        d.deserialize_seq(V::<N>)
    }
}

/// An `[f64; N]` field.
pub fn array<'de, D: Deserializer<'de>, const N: usize>(d: D) -> Result<[f64; N], D::Error> {
    Exact::<N>::deserialize(d).map(|e| e.0)
}

/// An optional `[f64; N]` field.
pub fn option<'de, D: Deserializer<'de>, const N: usize>(
    d: D,
) -> Result<Option<[f64; N]>, D::Error> {
    Option::<Exact<N>>::deserialize(d).map(|o| o.map(|e| e.0))
}

/// A list of `[f64; N]`.
pub fn arrays<'de, D: Deserializer<'de>, const N: usize>(d: D) -> Result<Vec<[f64; N]>, D::Error> {
    Vec::<Exact<N>>::deserialize(d).map(|v| v.into_iter().map(|e| e.0).collect())
}
