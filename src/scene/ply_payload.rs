//! The records of a PLY file that a mesh is made of: each vertex's position, normal and
//! texture coordinates, and each face's index list. A binary payload is read here straight
//! from its bytes, after ply-rs-bw has read the header: other properties and elements are
//! stepped over, and a file that ends early is named by element, record and byte. Text
//! payloads are read by ply-rs-bw and gathered into the same form.

use std::ops::Range;

use ply_rs_bw::ply::{ElementDef, Encoding, Header, PropertyType, ScalarType};
use rayon::prelude::*;

/// A PLY file's vertex and face records, and the index of each element's first record among
/// the records of all elements in order.
#[derive(Debug, Default, PartialEq)]
pub(super) struct PlyPayload {
    /// Per vertex x, y, z, nx, ny, nz, u and v as read; NaN where absent.
    pub vertices: Vec<[f64; 8]>,
    /// Each face's index list as a range of `indices`; `None` for a face without one.
    pub faces: Vec<Option<Range<usize>>>,
    /// The faces' vertex indices, one list after another.
    pub indices: Vec<i64>,
    pub first_vertex: u64,
    pub first_face: u64,
}

/// The names PLY writers give texture coordinates.
pub(super) const PLY_U: [&str; 4] = ["u", "s", "texture_u", "texture_s"];
pub(super) const PLY_V: [&str; 4] = ["v", "t", "texture_v", "texture_t"];

/// Where a vertex property goes among a vertex's eight numbers, if phongrt reads it.
pub(super) fn vertex_slot(name: &str) -> Option<usize> {
    Some(match name {
        "x" => 0,
        "y" => 1,
        "z" => 2,
        "nx" => 3,
        "ny" => 4,
        "nz" => 5,
        u if PLY_U.contains(&u) => 6,
        v if PLY_V.contains(&v) => 7,
        _ => return None,
    })
}

/// Whether a face property holds the face's vertex indices.
pub(super) fn is_index_list(name: &str) -> bool {
    name == "vertex_indices" || name == "vertex_index"
}

/// The binary payload that starts at byte `start` of `bytes`. An `Err` says where it breaks
/// off or holds a list length that cannot be.
///
/// An element starts where the records before it end, which is known before reading them when
/// their records have a fixed size (scalars only, as vertices usually are): the elements up to
/// the first one after a variable-sized element are read at once, on as many threads.
pub(super) fn read_binary_payload(
    header: &Header,
    bytes: &[u8],
    start: usize,
) -> Result<PlyPayload, String> {
    let big_endian = header.encoding == Encoding::BinaryBigEndian;
    let mut plans = Vec::with_capacity(header.elements.len());
    for element in header.elements.values() {
        plans.push(Plan::of(element)?);
    }
    let mut starts = vec![start];
    for plan in &plans {
        let end = plan
            .record_size
            .and_then(|size| size.checked_mul(plan.element.count))
            .and_then(|size| size.checked_add(starts[starts.len() - 1]))
            .filter(|&end| end <= bytes.len());
        match end {
            Some(end) => starts.push(end),
            None => break,
        }
    }
    // The last end is no element's start.
    starts.truncate(plans.len());
    let mut read: Vec<Result<(Records, usize), String>> = plans[..starts.len()]
        .par_iter()
        .zip(&starts)
        .map(|(plan, &at)| plan.read(bytes, at, big_endian))
        .collect();
    for plan in &plans[starts.len()..] {
        let at = match read.last() {
            Some(Ok((_, end))) => *end,
            _ => break,
        };
        read.push(plan.read(bytes, at, big_endian));
    }
    let mut payload = PlyPayload::default();
    let mut records = 0u64;
    for (plan, result) in plans.iter().zip(read) {
        let (element, _) = result?;
        match plan.kind {
            Kind::Vertex => {
                payload.first_vertex = records;
                payload.vertices = element.vertices;
            }
            Kind::Face => {
                payload.first_face = records;
                payload.faces = element.faces;
                payload.indices = element.indices;
            }
            Kind::Other => {}
        }
        records += plan.element.count as u64;
    }
    Ok(payload)
}

/// How one element's records are read: what each property is and where its values go.
struct Plan<'h> {
    element: &'h ElementDef,
    kind: Kind,
    fields: Vec<(&'h str, Shape, Target)>,
    /// Bytes of a record, when it has no lists.
    record_size: Option<usize>,
    /// Each scalar property read into a vertex slot: its byte offset in a record without
    /// lists, its type and the slot, in property order.
    slots: Vec<(usize, Number, usize)>,
}

/// One element's records as read.
#[derive(Default)]
struct Records {
    vertices: Vec<[f64; 8]>,
    faces: Vec<Option<Range<usize>>>,
    indices: Vec<i64>,
}

impl<'h> Plan<'h> {
    fn of(element: &'h ElementDef) -> Result<Self, String> {
        let kind = match element.name.as_str() {
            "vertex" => Kind::Vertex,
            "face" => Kind::Face,
            _ => Kind::Other,
        };
        let mut fields = Vec::with_capacity(element.properties.len());
        let mut record_size = Some(0);
        let mut slots = Vec::new();
        for property in element.properties.values() {
            let target = match kind {
                Kind::Vertex => vertex_slot(&property.name).map_or(Target::Nothing, Target::Slot),
                Kind::Face if is_index_list(&property.name) => Target::Indices,
                _ => Target::Nothing,
            };
            let shape = match &property.data_type {
                PropertyType::Scalar(t) => {
                    if let (Some(offset), Target::Slot(slot)) = (record_size, target) {
                        slots.push((offset, Number::of(t), slot));
                    }
                    record_size = record_size.map(|size| size + Number::of(t).size());
                    Shape::Scalar(Number::of(t))
                }
                PropertyType::List(ScalarType::Float | ScalarType::Double, _) => {
                    return Err(format!(
                        "{} property `{}` gives its list length as a float; PLY list lengths are integers",
                        element.name, property.name
                    ));
                }
                PropertyType::List(count, item) => {
                    record_size = None;
                    Shape::List(Number::of(count), Number::of(item))
                }
            };
            fields.push((property.name.as_str(), shape, target));
        }
        Ok(Self {
            element,
            kind,
            fields,
            record_size,
            slots,
        })
    }

    /// The element's records from byte `at` on, and where they end.
    fn read(&self, bytes: &[u8], at: usize, big_endian: bool) -> Result<(Records, usize), String> {
        let element = self.element;
        let mut input = Input {
            bytes,
            at,
            big_endian,
        };
        let mut out = Records::default();
        // Reserved no further than the bytes left could hold, so a header's count is not
        // trusted with memory.
        let most = input.left().min(element.count);
        match self.kind {
            Kind::Vertex => out.vertices.reserve(most),
            Kind::Face => {
                out.faces.reserve(most);
                out.indices.reserve(most.saturating_mul(3));
            }
            Kind::Other => {}
        }
        let first = match (self.kind, self.record_size, &self.fields[..]) {
            (_, _, &[(_, Shape::List(count_type, item), Target::Indices)]) => {
                index_lists(&mut input, (count_type, item), element.count, &mut out)
            }
            (Kind::Vertex, Some(size), _) => {
                fixed_vertices(&mut input, &self.slots, size, element.count, &mut out)
            }
            _ => 0,
        };
        for record in first..element.count {
            let mut vertex = [f64::NAN; 8];
            let mut face = None;
            for &(name, shape, target) in &self.fields {
                let broke = |at: usize, needed: usize| {
                    format!(
                        "{} {record} of {} (property `{name}`) needs {needed} bytes at byte {at}, but the file ends at byte {}",
                        element.name,
                        element.count,
                        bytes.len()
                    )
                };
                match shape {
                    Shape::Scalar(t) => {
                        let at = input.at;
                        let value = input.scalar(t).ok_or_else(|| broke(at, t.size()))?;
                        match target {
                            Target::Slot(slot) => vertex[slot] = value,
                            // An index "list" that is a scalar is no list.
                            Target::Indices => face = None,
                            Target::Nothing => {}
                        }
                    }
                    Shape::List(count_type, item) => {
                        let at = input.at;
                        let list = input.list(count_type, item).map_err(|e| match e {
                            ListBreak::Ends(needed) => broke(at, needed),
                            ListBreak::Length(count) => format!(
                                "{} {record} of {} (property `{name}`) has a list of length {count} at byte {at}",
                                element.name, element.count,
                            ),
                        })?;
                        if target == Target::Indices {
                            let first = out.indices.len();
                            face = input
                                .integers(item, list, &mut out.indices)
                                .then_some(first..out.indices.len());
                        }
                    }
                }
            }
            match self.kind {
                Kind::Vertex => out.vertices.push(vertex),
                Kind::Face => out.faces.push(face),
                Kind::Other => {}
            }
        }
        Ok((out, input.at))
    }
}

/// The records of a face element whose only property is its index list, of `count_type`
/// lengths and `item`s, read from `input` for as long as they are whole: the number of
/// records read, with `input` after the last. The general loop takes over from the first record
/// that is not (it says what is wrong with it), and float items, which `Input::integers`
/// refuses, are left to it entirely.
fn index_lists(
    input: &mut Input,
    (count_type, item): (Number, Number),
    records: usize,
    out: &mut Records,
) -> usize {
    for record in 0..records {
        let start = input.at;
        let Ok(list) = input.list(count_type, item) else {
            return record;
        };
        let first = out.indices.len();
        if !input.integers(item, list, &mut out.indices) {
            input.at = start;
            return record;
        }
        out.faces.push(Some(first..out.indices.len()));
    }
    records
}

/// The records of a vertex element without lists, `size` bytes each, whose `slots` properties
/// phongrt reads (see [`Plan::slots`]), read from `input` for as long as they are whole: the
/// number of records read, with `input` after the last. Each record is cut from the bytes at
/// once rather than value by value; the general loop takes over from the first record that is
/// not whole, and says so.
fn fixed_vertices(
    input: &mut Input,
    slots: &[(usize, Number, usize)],
    size: usize,
    records: usize,
    out: &mut Records,
) -> usize {
    if size == 0 {
        return 0;
    }
    let whole = records.min(input.left() / size);
    let end = input.at + whole * size;
    for record in input.bytes[input.at..end].chunks_exact(size) {
        let mut vertex = [f64::NAN; 8];
        for &(offset, t, slot) in slots {
            let mut value = Input {
                bytes: record,
                at: offset,
                big_endian: input.big_endian,
            };
            // Always there: the offsets lie inside a record of `size` bytes.
            if let Some(v) = value.scalar(t) {
                vertex[slot] = v;
            }
        }
        out.vertices.push(vertex);
    }
    input.at = end;
    whole
}

/// Which of phongrt's records an element holds.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Kind {
    Vertex,
    Face,
    Other,
}

/// How a property is laid out: one value, or a length and that many values.
#[derive(Clone, Copy)]
enum Shape {
    Scalar(Number),
    List(Number, Number),
}

/// A PLY scalar type.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Number {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Number {
    fn of(t: &ScalarType) -> Self {
        match t {
            ScalarType::Char => Self::I8,
            ScalarType::UChar => Self::U8,
            ScalarType::Short => Self::I16,
            ScalarType::UShort => Self::U16,
            ScalarType::Int => Self::I32,
            ScalarType::UInt => Self::U32,
            ScalarType::Float => Self::F32,
            ScalarType::Double => Self::F64,
        }
    }

    /// Bytes of one value.
    fn size(self) -> usize {
        match self {
            Self::I8 | Self::U8 => 1,
            Self::I16 | Self::U16 => 2,
            Self::I32 | Self::U32 | Self::F32 => 4,
            Self::F64 => 8,
        }
    }
}

/// Where a property's values go.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Target {
    /// One of a vertex's eight numbers.
    Slot(usize),
    /// The face's vertex indices.
    Indices,
    Nothing,
}

/// Why a list could not be read: the bytes end before its first `needed` bytes (its length
/// included), or its length is negative.
enum ListBreak {
    Ends(usize),
    Length(i64),
}

/// The payload's bytes and the position of the next value.
struct Input<'a> {
    bytes: &'a [u8],
    at: usize,
    big_endian: bool,
}

impl<'a> Input<'a> {
    fn left(&self) -> usize {
        self.bytes.len().saturating_sub(self.at)
    }

    /// The next `N` bytes, in little-endian order.
    #[inline(always)]
    fn take<const N: usize>(&mut self) -> Option<[u8; N]> {
        let word: [u8; N] = self
            .bytes
            .get(self.at..self.at.checked_add(N)?)?
            .try_into()
            .ok()?;
        self.at += N;
        Some(little_endian(word, self.big_endian))
    }

    /// The bytes of the next list, of a `count_type` length and that many `item` values; on a
    /// break, the input stays where it was.
    #[inline(always)]
    fn list(&mut self, count_type: Number, item: Number) -> Result<&'a [u8], ListBreak> {
        let start = self.at;
        let count_size = count_type.size();
        let count = self
            .integer(count_type)
            .ok_or(ListBreak::Ends(count_size))?;
        let Ok(count) = usize::try_from(count) else {
            self.at = start;
            return Err(ListBreak::Length(count));
        };
        let list_bytes = count.saturating_mul(item.size());
        if self.left() < list_bytes {
            self.at = start;
            return Err(ListBreak::Ends(count_size.saturating_add(list_bytes)));
        }
        let list = &self.bytes[self.at..self.at + list_bytes];
        self.at += list_bytes;
        Ok(list)
    }

    /// Appends the integers of type `t` in `list` (whole values, in this input's byte order)
    /// to `out`; `false`, appending nothing, for a float type.
    #[inline(always)]
    fn integers(&self, t: Number, list: &[u8], out: &mut Vec<i64>) -> bool {
        let big_endian = self.big_endian;
        // Word by word over the whole list, which holds whole values only, rather than a
        // bounds check per value.
        match t {
            Number::I8 => out.extend(list.iter().map(|&b| i64::from(b as i8))),
            Number::U8 => out.extend(list.iter().map(|&b| i64::from(b))),
            Number::I16 => {
                out.extend(words(list, big_endian).map(|w| i64::from(i16::from_le_bytes(w))))
            }
            Number::U16 => {
                out.extend(words(list, big_endian).map(|w| i64::from(u16::from_le_bytes(w))))
            }
            Number::I32 => {
                out.extend(words(list, big_endian).map(|w| i64::from(i32::from_le_bytes(w))))
            }
            Number::U32 => {
                out.extend(words(list, big_endian).map(|w| i64::from(u32::from_le_bytes(w))))
            }
            Number::F32 | Number::F64 => return false,
        }
        true
    }

    /// The next value of type `t`, as a number.
    #[inline(always)]
    fn scalar(&mut self, t: Number) -> Option<f64> {
        Some(match t {
            Number::F32 => f32::from_le_bytes(self.take()?) as f64,
            Number::F64 => f64::from_le_bytes(self.take()?),
            _ => self.integer(t)? as f64,
        })
    }

    /// The next value of integer type `t`; `None` at the end of the bytes or for a float
    /// type, which list lengths and the index lists read here are not.
    #[inline(always)]
    fn integer(&mut self, t: Number) -> Option<i64> {
        Some(match t {
            Number::I8 => i8::from_le_bytes(self.take()?) as i64,
            Number::U8 => u8::from_le_bytes(self.take()?) as i64,
            Number::I16 => i16::from_le_bytes(self.take()?) as i64,
            Number::U16 => u16::from_le_bytes(self.take()?) as i64,
            Number::I32 => i32::from_le_bytes(self.take()?) as i64,
            Number::U32 => u32::from_le_bytes(self.take()?) as i64,
            Number::F32 | Number::F64 => return None,
        })
    }
}

/// A `word` of the payload in little-endian order (it is in `big_endian` order in the file).
#[inline(always)]
fn little_endian<const N: usize>(mut word: [u8; N], big_endian: bool) -> [u8; N] {
    if big_endian {
        word.reverse();
    }
    word
}

/// The `N`-byte words of `list` in little-endian order, as [`little_endian`] gives them.
#[inline(always)]
fn words<const N: usize>(list: &[u8], big_endian: bool) -> impl Iterator<Item = [u8; N]> + '_ {
    let (words, _) = list.as_chunks::<N>();
    words.iter().map(move |&w| little_endian(w, big_endian))
}
