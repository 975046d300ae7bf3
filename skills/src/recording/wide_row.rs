//! The common data row read 32 bytes at a time (x86-64 with AVX2, picked at run time).
//!
//! - [`WideRows::row`]: one pass of AVX2 byte compares over the 32 bytes at the row's start
//!   gives bit masks of its digits, commas, points, minus signs and newline ([`Classes`]). The
//!   row's [`Shape`] (its length and where its commas, points and minus signs are) gives its
//!   [`Layout`]: where each cell's integer and fraction digits end and how many there are.
//!   Rows of a recording mostly share a shape, so the layout of the last shape is kept and
//!   worked out again only when the shape changes. Each cell's digits then become one integer
//!   eight at a time: both runs at once when they have at most 8 digits together (the integer
//!   digits shifted next to the fraction's), the three cells of such a row in one AVX2
//!   sequence ([`Layout::values`]); else each run by itself ([`digits_value`], SWAR).
//! - It takes a row of three plain decimals (`-` allowed first, at most one point, at most 8
//!   digits on each side of it) ending in `\n` within the 32 bytes, and gives the values that
//!   [`super::fast_decimal`] gives: the same integer mantissa `m <= 2^53` divided once by the
//!   same power of ten. Any other row (`+`, an exponent, `\r\n`, a longer row or cell, fewer
//!   than 32 bytes left, ...) is `None`, and the caller reads it the scalar way.

use std::arch::x86_64::{__m256d, __m256i};

use pulp::x86::V3;

use super::{fast_row, parse_rows, ReadRow, Recording, RecordingError, POW10, SAFE_MANTISSA};

/// [`super::parse_csv`] of `bytes` with rows read by [`WideRows`], for [`V3::vectorize`]:
/// everything down to the compares is inlined into its AVX2 entry.
pub(super) struct ParseWide<'a> {
    pub simd: V3,
    pub bytes: &'a [u8],
}

impl pulp::NullaryFnOnce for ParseWide<'_> {
    type Output = Result<Recording, RecordingError>;

    #[inline(always)]
    fn call(self) -> Self::Output {
        let mut rows = WideRows {
            simd: self.simd,
            layout: None,
        };
        parse_rows(self.bytes, &mut rows)
    }
}

/// The row reader: [`WideRows::row`], and [`fast_row`] where it declines.
struct WideRows {
    simd: V3,
    /// The layout of the last shape read.
    layout: Option<Layout>,
}

impl ReadRow for WideRows {
    #[inline(always)]
    fn read_row(&mut self, bytes: &[u8], start: usize) -> Option<([f64; 3], usize)> {
        self.row(bytes, start).or_else(|| fast_row(bytes, start))
    }
}

/// One bit per byte of a 32-byte chunk (bit `i` for byte `i`), for each class of byte.
struct Classes {
    digit: u32,
    comma: u32,
    point: u32,
    minus: u32,
    newline: u32,
}

#[inline(always)]
fn classify(simd: V3, chunk: [u8; 32]) -> Classes {
    let bytes: __m256i = pulp::bytemuck::cast(chunk);
    let splat = |b: u8| simd.avx._mm256_set1_epi8(b as i8);
    let bits = |lanes: __m256i| simd.avx2._mm256_movemask_epi8(lanes) as u32;
    let equal = |b: u8| bits(simd.avx2._mm256_cmpeq_epi8(bytes, splat(b)));
    // A digit is a byte whose distance above '0' (wrapping) is at most 9.
    let above_zero = simd.avx2._mm256_sub_epi8(bytes, splat(b'0'));
    let at_most_nine = simd.avx2._mm256_min_epu8(above_zero, splat(9));
    Classes {
        digit: bits(simd.avx2._mm256_cmpeq_epi8(at_most_nine, above_zero)),
        comma: equal(b','),
        point: equal(b'.'),
        minus: equal(b'-'),
        newline: equal(b'\n'),
    }
}

/// A row's length (before its newline) and its commas, points and minus signs (bit `i` for
/// byte `i`); every other byte of it is a digit.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Shape {
    len: u32,
    comma: u32,
    point: u32,
    minus: u32,
}

/// How to read the three cells of rows of one [`Shape`].
#[derive(Clone, Copy, Debug)]
struct Layout {
    shape: Shape,
    cells: [CellLayout; 3],
    /// Every cell has at most 8 digits: the three are converted together ([`Layout::values`]).
    joined: bool,
    /// Per cell, `10^f` and the sign (`-0.0` for a negative cell, else `0.0`), and a fourth
    /// lane that divides 0 by 1.
    divisors: [f64; 4],
    signs: [f64; 4],
}

/// One cell of a [`Layout`]. Digit runs are read as the 8-byte word before their end (at
/// row byte `int_end` or `frac_end`: [`word`]) masked by `int_keep` or `frac_keep`, which keep the
/// low nibbles of the run's bytes only. When both runs have at most 8 digits together
/// (`joined`), the integer digits are shifted down by `int_shift` bits next to the fraction's
/// and all are converted at once; otherwise each run is, and they are combined by `frac_scale`.
#[derive(Clone, Copy, Debug)]
struct CellLayout {
    int_end: usize,
    int_keep: u64,
    frac_end: usize,
    frac_keep: u64,
    joined: bool,
    int_shift: u32,
    /// `10^f` for `f` fraction digits, as an integer and as `f64`.
    frac_scale: u64,
    divisor: f64,
    negative: bool,
}

/// `10^i` for the fraction lengths taken.
const POW10_INT: [u64; 9] = [
    1,
    10,
    100,
    1_000,
    10_000,
    100_000,
    1_000_000,
    10_000_000,
    100_000_000,
];

impl WideRows {
    /// The three values of the row at `bytes[start..]` and the index after its newline, or
    /// `None` (see the module doc).
    #[inline(always)]
    fn row(&mut self, bytes: &[u8], start: usize) -> Option<([f64; 3], usize)> {
        // The digit words reach up to 8 bytes before the row.
        if start < 8 {
            return None;
        }
        let chunk: [u8; 32] = bytes.get(start..start + 32)?.try_into().ok()?;
        let classes = classify(self.simd, chunk);
        let len = classes.newline.trailing_zeros();
        let in_row = 1u32.checked_shl(len)?.wrapping_sub(1);
        let allowed = classes.digit | classes.comma | classes.point | classes.minus;
        if in_row & !allowed != 0 {
            return None;
        }
        let shape = Shape {
            len,
            comma: classes.comma & in_row,
            point: classes.point & in_row,
            minus: classes.minus & in_row,
        };
        if self
            .layout
            .as_ref()
            .is_none_or(|layout| layout.shape != shape)
        {
            self.layout = Some(Layout::of(shape)?);
        }
        let layout = self.layout.as_ref()?;
        let [time, width, effort] = &layout.cells;
        // Row bytes `start - 8..` as the words' frame: the word ending at row byte `e` is
        // `row[e..e + 8]`.
        let row = bytes.get(start - 8..)?;
        let values = if layout.joined {
            let words = [time.digits(row)?, width.digits(row)?, effort.digits(row)?];
            layout.values(self.simd, words)
        } else {
            [time.read(row)?, width.read(row)?, effort.read(row)?]
        };
        Some((values, start + len as usize + 1))
    }
}

impl Layout {
    /// The layout of a shape, or `None` if it is not three cells that [`CellLayout::of`] takes.
    fn of(shape: Shape) -> Option<Layout> {
        if shape.comma.count_ones() != 2 {
            return None;
        }
        let first = shape.comma.trailing_zeros();
        let second = (shape.comma & (shape.comma - 1)).trailing_zeros();
        let cells = [
            CellLayout::of(&shape, 0, first)?,
            CellLayout::of(&shape, first + 1, second)?,
            CellLayout::of(&shape, second + 1, shape.len)?,
        ];
        let lane = |f: fn(&CellLayout) -> f64, fourth: f64| {
            [f(&cells[0]), f(&cells[1]), f(&cells[2]), fourth]
        };
        Some(Layout {
            shape,
            cells,
            joined: cells.iter().all(|c| c.joined),
            divisors: lane(|c| c.divisor, 1.0),
            signs: lane(|c| if c.negative { -0.0 } else { 0.0 }, 0.0),
        })
    }

    /// The three cells' values from their joined digit words ([`CellLayout::digits`]), at
    /// once: the SWAR steps of [`digits_value`] as AVX2 multiply-adds (pairs, quads, eights),
    /// then one conversion, one division and one sign flip for the three. The same integers
    /// and the same correctly rounded quotients as [`CellLayout::read`].
    #[inline(always)]
    fn values(&self, simd: V3, [a, b, c]: [u64; 3]) -> [f64; 3] {
        let (avx, avx2) = (simd.avx, simd.avx2);
        let digits = avx._mm256_set_epi64x(0, c as i64, b as i64, a as i64);
        // Byte 2k is the more significant digit of pair k: 10 d[2k] + d[2k+1] (i16 [10, 1]).
        let pairs = avx2._mm256_maddubs_epi16(digits, avx._mm256_set1_epi16(0x010A));
        // 100 pair[2k] + pair[2k+1] (i16 [100, 1]): two 4-digit numbers per word.
        let quads = avx2._mm256_madd_epi16(pairs, avx._mm256_set1_epi32(0x0001_0064));
        // Both below 10^4, packed to u16 within each 128-bit half, then 10^4 hi + lo.
        let packed = avx2._mm256_packus_epi32(quads, quads);
        let eights = avx2._mm256_madd_epi16(packed, avx._mm256_set1_epi32(0x0001_2710));
        // Halves hold [a, b, a, b] and [c, 0, c, 0]: gather a, b, c, 0 into the low half.
        let order = avx._mm256_setr_epi32(0, 1, 4, 5, 0, 0, 0, 0);
        let mantissas = avx2._mm256_permutevar8x32_epi32(eights, order);
        let mantissas = avx._mm256_cvtepi32_pd(avx._mm256_castsi256_si128(mantissas));
        let divisors: __m256d = pulp::bytemuck::cast(self.divisors);
        let signs: __m256d = pulp::bytemuck::cast(self.signs);
        let values = avx._mm256_xor_pd(avx._mm256_div_pd(mantissas, divisors), signs);
        let [time, width, effort, _]: [f64; 4] = pulp::bytemuck::cast(values);
        [time, width, effort]
    }
}

impl CellLayout {
    /// The layout of the cell at row bytes `from..to`: `None` unless it is a `-` (first, at
    /// most), digits and at most one point, with at least one digit and at most 8 on each side.
    fn of(shape: &Shape, from: u32, to: u32) -> Option<CellLayout> {
        let span = (1u32 << to) - (1u32 << from);
        let negative = shape.minus & (1 << from) != 0;
        let points = shape.point & span;
        if shape.minus & span & !(1 << from) != 0 || points & points.wrapping_sub(1) != 0 {
            return None;
        }
        let point = if points == 0 {
            to
        } else {
            points.trailing_zeros()
        };
        let int_digits = point.checked_sub(from + u32::from(negative))?;
        let frac_digits = (to - point).saturating_sub(1);
        if int_digits + frac_digits == 0 || int_digits > 8 || frac_digits > 8 {
            return None;
        }
        Some(CellLayout {
            int_end: point as usize,
            int_keep: keep_last(int_digits),
            frac_end: to as usize,
            frac_keep: keep_last(frac_digits),
            joined: int_digits + frac_digits <= 8,
            // With no integer digit the word is 0 (and a shift by 64 would overflow).
            int_shift: if int_digits == 0 { 0 } else { 8 * frac_digits },
            frac_scale: POW10_INT[frac_digits as usize],
            divisor: POW10[frac_digits as usize],
            negative,
        })
    }

    /// A joined cell's digit word in `row` (the row's bytes from 8 before its start): its
    /// integer digits shifted next to its fraction digits, one digit value per byte.
    #[inline(always)]
    fn digits(&self, row: &[u8]) -> Option<u64> {
        let int = word(row, self.int_end)? & self.int_keep;
        let frac = word(row, self.frac_end)? & self.frac_keep;
        Some((int >> self.int_shift) | frac)
    }

    /// This cell's value in `row`, the row's bytes from 8 before its start.
    #[inline(always)]
    fn read(&self, row: &[u8]) -> Option<f64> {
        let mantissa = if self.joined {
            // At most 8 digits: below 10^8, exact.
            digits_value(self.digits(row)?)
        } else {
            let int = word(row, self.int_end)? & self.int_keep;
            let frac = word(row, self.frac_end)? & self.frac_keep;
            let mantissa = digits_value(int) * self.frac_scale + digits_value(frac);
            if mantissa > SAFE_MANTISSA {
                return None;
            }
            mantissa
        };
        let value = mantissa as f64 / self.divisor;
        Some(if self.negative { -value } else { value })
    }
}

/// The 8 bytes before row byte `end` as one little-endian word (`row` starts 8 bytes before
/// the row).
#[inline(always)]
fn word(row: &[u8], end: usize) -> Option<u64> {
    Some(u64::from_le_bytes(row.get(end..end + 8)?.try_into().ok()?))
}

/// The mask that keeps the low nibbles of the top `count <= 8` bytes of a word: the digits of
/// a run of `count` that ends at the word's end.
fn keep_last(count: u32) -> u64 {
    0x0F0F_0F0F_0F0F_0F0F & u64::MAX.checked_shl(8 * (8 - count)).unwrap_or(0)
}

/// The integer of a word of 8 digit values (one per byte, the first byte the most significant
/// digit; cleared bytes are leading zeros): pairs, quads and the eight combined by three
/// multiplications.
#[inline(always)]
fn digits_value(digits: u64) -> u64 {
    let pairs = (digits.wrapping_mul(10 << 8 | 1) >> 8) & 0x00FF_00FF_00FF_00FF;
    let quads = (pairs.wrapping_mul(100 << 16 | 1) >> 16) & 0x0000_FFFF_0000_FFFF;
    quads.wrapping_mul(10_000 << 32 | 1) >> 32
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

    /// A row reader's answer: the values and the index after the row.
    type RowRead = Option<([f64; 3], usize)>;

    /// Reads `row` placed after 8 bytes of lead-in and followed by 40 bytes of padding, both
    /// ways; `None` when AVX2 is absent.
    fn both(row_text: &str) -> Option<(RowRead, RowRead)> {
        let simd = V3::try_new()?;
        let text = format!("12345678{row_text}{}", "9".repeat(40));
        let bytes = text.as_bytes();
        let mut rows = WideRows { simd, layout: None };
        Some((rows.row(bytes, 8), fast_row(bytes, 8)))
    }

    #[test]
    fn eight_digits_of_every_length() {
        let text = b"x:98765432";
        let word = u64::from_le_bytes(text[2..].try_into().unwrap());
        for count in 0..=8u32 {
            let expected = if count == 0 {
                0
            } else {
                std::str::from_utf8(&text[10 - count as usize..])
                    .unwrap()
                    .parse()
                    .unwrap()
            };
            assert_eq!(digits_value(word & keep_last(count)), expected, "{count}");
        }
    }

    #[test]
    fn rows_it_declines_go_the_scalar_way() {
        let Some(_) = V3::try_new() else { return };
        for declined in [
            "+1.5,2,3\n",
            "1e3,2,3\n",
            "1.5,2,3\r\n",
            "1,2\n",
            "1,2,3,4\n",
            "1.2.3,2,3\n",
            "1-2,2,3\n",
            "-,2,3\n",
            ".,2,3\n",
            ",2,3\n",
            "123456789.5,2,3\n",
            "1.123456789,2,3\n",
            "1.5, 2,3\n",
            "1000000000.123456789012345678,2,3\n",
        ] {
            let (wide, _) = both(declined).unwrap();
            assert_eq!(wide, None, "{declined:?}");
        }
    }

    #[test]
    fn rows_it_takes_read_as_the_scalar_way() {
        let Some(_) = V3::try_new() else { return };
        for taken in [
            "0.000000,53.0015,-0.01086\n",
            "12.,.5,-.25\n",
            "-0,0,00000000.00000000\n",
            "12345678.1234567,1.12345678,-0\n",
        ] {
            let (wide, scalar) = both(taken).unwrap();
            assert!(wide.is_some(), "{taken:?}");
            assert_eq!(wide, scalar, "{taken:?}");
        }
    }

    proptest::proptest! {
        #[test]
        fn any_decimal_row_reads_bit_identically_or_is_declined(
            cells in proptest::collection::vec("-?[0-9]{0,10}(\\.[0-9]{0,10})?", 3),
            ending in "(\\n|\\r\\n|,\\n|\\n1,2,3\\n)",
        ) {
            let text = format!("{}{ending}", cells.join(","));
            if let Some((wide, scalar)) = both(&text) {
                if let Some((values, next)) = wide {
                    proptest::prop_assert_eq!(Some((values, next)), scalar, "{:?}", text);
                    for (value, cell) in values.iter().zip(&cells) {
                        let std: f64 = cell.parse().unwrap();
                        proptest::prop_assert_eq!(value.to_bits(), std.to_bits(), "{}", cell);
                    }
                } else {
                    // Declined only outside its shape: a longer row, a long side, no digit.
                    let long_side = cells.iter().any(|c| {
                        c.trim_start_matches('-').split('.').any(|side| side.len() > 8)
                    });
                    let no_digit = cells.iter().any(|c| !c.bytes().any(|b| b.is_ascii_digit()));
                    let over_2_53 = cells.iter().any(|c| c.bytes().filter(u8::is_ascii_digit).count() > 15);
                    let shaped = ending.starts_with('\n') && text.find('\n').unwrap() < 32;
                    proptest::prop_assert!(long_side || no_digit || over_2_53 || !shaped, "{:?}", text);
                }
            }
        }
    }
}
