//! Rendering a film in parts in separate processes (the tasks of a cluster job) and putting the
//! parts together bit for bit.
//!
//! ```text
//! phongrt render scenes/big_mesh.ron --shard 3/8 -o parts/3.exr    # for each of 0/8 … 7/8
//! phongrt merge parts/*.exr -o big_mesh.png
//! ```
//!
//! Shard `I/N` is whole rows of 8×8 blocks: the film's block rows shared out evenly, so that
//! every pixel of a part is the same pixel of a render of the whole film ([`Shard::rows`]). A
//! part is an EXR whose data window is its rows and whose display window is the whole film
//! (OpenEXR's convention for a partial image), with attributes that say what it belongs to
//! ([`PartIdentity`]): phongrt's version, a digest of the scene file and of every mesh it loads,
//! the film, the settings that change pixels, and `I/N`. [`merge`] checks that the parts belong
//! together and cover the film exactly once, and names the shards that are missing.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::image::{ExrPart, Image, read_exr_part};
use crate::render::{BLOCK, RenderOptions};
use crate::scene::{Film, InputError, check_film_limits};

/// Part `index` of `count`, numbered from 0.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub struct Shard {
    /// Which part, from 0.
    pub index: u32,
    /// How many parts.
    pub count: u32,
}

impl std::str::FromStr for Shard {
    type Err = String;

    /// `I/N`, two whole numbers with `I < N`.
    fn from_str(s: &str) -> Result<Self, String> {
        let bad = || format!("expected I/N, two whole numbers such as 3/8, got `{s}`");
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let (index, count): (u32, u32) = (
            i.trim().parse().map_err(|_| bad())?,
            n.trim().parse().map_err(|_| bad())?,
        );
        if count == 0 {
            return Err(format!("`{s}`: the number of shards must be at least 1"));
        }
        if index >= count {
            return Err(format!(
                "`{s}`: shards of {count} are numbered 0 to {}",
                count - 1
            ));
        }
        Ok(Shard { index, count })
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl Shard {
    /// The film rows of this part (`start..end`) of a film `height` pixels high: block rows
    /// `index·B/N` to `(index+1)·B/N` of its `B` rows of 8×8 blocks. More shards than block
    /// rows would leave some empty, and are refused.
    pub fn rows(&self, height: u32) -> Result<(u32, u32), String> {
        let blocks = height.div_ceil(BLOCK) as u64;
        if self.count as u64 > blocks {
            return Err(format!(
                "a film {height} pixels high has {blocks} rows of {BLOCK}×{BLOCK} blocks, so it splits into at most {blocks} shards, not {}",
                self.count
            ));
        }
        let row = |part: u64| ((part * blocks / self.count as u64) * BLOCK as u64) as u32;
        let start = row(self.index as u64);
        let end = row(self.index as u64 + 1).min(height);
        Ok((start, end))
    }
}

/// What a part belongs to: the parts of one render agree on everything but the shard index.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PartIdentity {
    /// The phongrt version that rendered it.
    pub version: String,
    /// The digest of the scene file and its meshes (`Scene::inputs`).
    pub inputs: String,
    /// The film, `WxH`.
    pub film: String,
    /// Everything else that changes pixels: samples, sampling, the terminator fix.
    pub settings: String,
    /// Which part.
    pub shard: Shard,
}

/// The EXR attribute that holds a part's identity, one `name: value` line per field in the
/// order of [`FIELDS`]. One attribute rather than one per field: exr keeps a header's own
/// attributes in a hash map, whose order (and so the file's bytes) changes from run to run.
const ATTRIBUTE: &str = "phongrt.part";
/// The identity's fields, in the order of [`ATTRIBUTE`]'s lines.
const FIELDS: [&str; 5] = ["version", "inputs", "film", "settings", "shard"];

impl PartIdentity {
    /// The identity of shard `shard` of a render of `film` with `options`, from scene inputs
    /// with digest `inputs`.
    pub fn new(inputs: &str, film: &Film, options: &RenderOptions, shard: Shard) -> Self {
        Self {
            version: env!("CARGO_PKG_VERSION").to_string(),
            inputs: inputs.to_string(),
            film: format!("{}x{}", film.width, film.height),
            settings: format!(
                "{} samples, {:?}, terminator fix {}",
                film.samples, options.sampling, options.terminator_fix
            ),
            shard,
        }
    }

    /// As EXR text attributes: the one, `phongrt.part`, a `name: value` line per field.
    pub fn attributes(&self) -> Vec<(String, String)> {
        let values = [
            self.version.clone(),
            self.inputs.clone(),
            self.film.clone(),
            self.settings.clone(),
            self.shard.to_string(),
        ];
        let lines: Vec<String> = FIELDS
            .iter()
            .zip(values)
            .map(|(name, value)| format!("{name}: {value}"))
            .collect();
        vec![(ATTRIBUTE.to_string(), lines.join("\n"))]
    }

    /// Back from the attributes of a part; `None` when [`ATTRIBUTE`] is missing or malformed.
    fn from_attributes(attributes: &[(String, String)]) -> Option<Self> {
        let (_, text) = attributes.iter().find(|(n, _)| n == ATTRIBUTE)?;
        let lines: Vec<&str> = text.lines().collect();
        let [version, inputs, film, settings, shard] = lines[..] else {
            return None;
        };
        let value = |line: &str, field: usize| {
            let (name, value) = line.split_once(": ")?;
            (name == FIELDS[field]).then(|| value.to_string())
        };
        Some(Self {
            version: value(version, 0)?,
            inputs: value(inputs, 1)?,
            film: value(film, 2)?,
            settings: value(settings, 3)?,
            shard: value(shard, 4)?.parse().ok()?,
        })
    }

    /// The film's width and height.
    fn size(&self) -> Option<(u32, u32)> {
        let (w, h) = self.film.split_once('x')?;
        Some((w.parse().ok()?, h.parse().ok()?))
    }
}

/// The EXR form of shard `identity.shard` of a film `width`×`height`, whose rows start at
/// `first_row`.
pub fn exr_part(identity: &PartIdentity, width: u32, height: u32, first_row: u32) -> ExrPart {
    ExrPart {
        display: (width, height),
        first_row,
        attributes: identity.attributes(),
    }
}

/// Why parts do not make a film.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct MergeError(pub String);

/// A film put together from all its parts.
#[derive(Clone, Debug)]
pub struct Merged {
    /// The whole film.
    pub image: Image,
    /// What the parts were.
    pub identity: PartIdentity,
}

/// Reads the parts at `paths` and puts them together, after checking that they are parts of
/// one render (same version, inputs, film, settings and shard count), that no shard is given
/// twice, that each holds exactly its shard's rows, and that none is missing.
pub fn merge(paths: &[PathBuf]) -> Result<Merged, crate::Error> {
    let first = paths
        .first()
        .ok_or_else(|| MergeError("no parts given".into()))?;
    // Each part goes into the film as soon as it is checked, so that merging holds the film
    // and one part, not every part.
    let mut film: Option<(PathBuf, PartIdentity, Image)> = None;
    let mut given: BTreeMap<u32, PathBuf> = BTreeMap::new();
    for path in paths {
        let (image, part) = read_exr_part(path)?;
        let identity = PartIdentity::from_attributes(&part.attributes).ok_or_else(|| {
            InputError::new(
                crate::scene::InputErrorKind::Invalid,
                path,
                "is not a part written by `phongrt render --shard` (it lacks the phongrt.part attribute)",
            )
        })?;
        if let Some((other, known, _)) = &film {
            check_same_render(path, &identity, other, known)?;
        }
        let (width, _) = check_rows(path, &identity, &part, &image)?;
        if let Some(other) = given.get(&identity.shard.index) {
            return Err(MergeError(format!(
                "shard {} is given twice: {} and {}",
                identity.shard,
                other.display(),
                path.display()
            ))
            .into());
        }
        given.insert(identity.shard.index, path.clone());
        let (_, _, whole) = film.get_or_insert_with(|| {
            let (width, height) = part.display;
            (path.clone(), identity.clone(), Image::new(width, height))
        });
        let offset = (part.first_row * width) as usize;
        whole.pixels[offset..offset + image.pixels.len()].copy_from_slice(&image.pixels);
    }
    let (_, identity, image) = film.expect("at least one part was read");
    let count = identity.shard.count;
    let missing: Vec<u32> = (0..count).filter(|i| !given.contains_key(i)).collect();
    if !missing.is_empty() {
        return Err(MergeError(missing_message(&missing, count, first)).into());
    }
    Ok(Merged { image, identity })
}

fn missing_message(missing: &[u32], count: u32, first: &Path) -> String {
    let list =
        |f: &dyn Fn(u32) -> String| missing.iter().map(|&i| f(i)).collect::<Vec<_>>().join(", ");
    format!(
        "missing {} of the {count} shards of the render {} belongs to: {}; render only those again with {}",
        missing.len(),
        first.display(),
        list(&|i| i.to_string()),
        list(&|i| format!("--shard {i}/{count}"))
    )
}

/// That the part at `path` belongs to the same render as the one at `other`.
fn check_same_render(
    path: &Path,
    identity: &PartIdentity,
    other: &Path,
    known: &PartIdentity,
) -> Result<(), MergeError> {
    let differs = |what: &str, a: &str, b: &str| {
        MergeError(format!(
            "{} and {} are parts of different renders: their {what} differ ({a} against {b})",
            path.display(),
            other.display()
        ))
    };
    if identity.version != known.version {
        return Err(differs(
            "phongrt versions",
            &identity.version,
            &known.version,
        ));
    }
    if identity.inputs != known.inputs {
        return Err(differs(
            "scenes or meshes",
            &identity.inputs[..12.min(identity.inputs.len())],
            &known.inputs[..12.min(known.inputs.len())],
        ));
    }
    if identity.film != known.film {
        return Err(differs("films", &identity.film, &known.film));
    }
    if identity.settings != known.settings {
        return Err(differs("settings", &identity.settings, &known.settings));
    }
    if identity.shard.count != known.shard.count {
        return Err(differs(
            "shard counts",
            &identity.shard.count.to_string(),
            &known.shard.count.to_string(),
        ));
    }
    Ok(())
}

/// That the part at `path` holds exactly its shard's rows of its film.
fn check_rows(
    path: &Path,
    identity: &PartIdentity,
    part: &ExrPart,
    image: &Image,
) -> Result<(u32, u32), crate::Error> {
    let bad = |m: String| MergeError(format!("{}: {m}", path.display()));
    let (width, height) = identity
        .size()
        .ok_or_else(|| bad(format!("its film `{}` is not WxH", identity.film)))?;
    check_film_limits(width as u64, height as u64, 1).map_err(|(_, m)| bad(m))?;
    if part.display != (width, height) {
        return Err(bad(format!(
            "its display window is {}x{}, not the film's {width}x{height}",
            part.display.0, part.display.1
        ))
        .into());
    }
    let (start, end) = identity.shard.rows(height).map_err(bad)?;
    let rows = (part.first_row, part.first_row + image.height);
    if rows != (start, end) || image.width != width {
        return Err(bad(format!(
            "it holds rows {}..{} of width {}, but shard {} of this film is rows {start}..{end} of width {width}",
            rows.0, rows.1, image.width, identity.shard
        ))
        .into());
    }
    Ok((width, height))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_parse_and_refuse_what_is_not_i_of_n() {
        assert_eq!("3/8".parse(), Ok(Shard { index: 3, count: 8 }));
        for bad in ["8/8", "0/0", "3", "a/8", "-1/8", "1.5/8", "3/8/2", ""] {
            assert!(bad.parse::<Shard>().is_err(), "{bad}");
        }
    }

    #[test]
    fn shards_cover_the_film_once_in_whole_block_rows() {
        for (height, count) in [(240, 1), (240, 7), (241, 31), (1080, 8), (8, 1), (9, 2)] {
            let mut next = 0;
            for index in 0..count {
                let (start, end) = Shard { index, count }.rows(height).unwrap();
                assert_eq!(start, next, "{height} {index}/{count}");
                assert!(end > start && start % BLOCK == 0);
                next = end;
            }
            assert_eq!(next, height);
        }
        assert!(
            Shard {
                index: 0,
                count: 31
            }
            .rows(240)
            .is_err()
        );
    }

    #[test]
    fn an_identity_reads_back_from_its_attribute_and_a_broken_one_does_not() {
        let identity = PartIdentity {
            version: "1.2.3".into(),
            inputs: "00ff".into(),
            film: "96x76".into(),
            settings: "4 samples, Uniform, terminator fix true".into(),
            shard: Shard { index: 2, count: 3 },
        };
        let attributes = identity.attributes();
        let back = PartIdentity::from_attributes(&attributes).unwrap();
        assert_eq!(back.attributes(), attributes);
        let text = &attributes[0].1;
        let broken = [
            text.replace("film: ", "films: "),
            text.replace("\nshard: 2/3", ""),
            format!("{text}\nextra: 1"),
            text.replace("shard: 2/3", "shard: 3/3"),
            text.replace(": ", "="),
        ];
        for broken in broken {
            let attributes = [(ATTRIBUTE.to_string(), broken.clone())];
            assert!(
                PartIdentity::from_attributes(&attributes).is_none(),
                "{broken:?}"
            );
        }
        let renamed = [("phongrt.other".to_string(), text.clone())];
        assert!(PartIdentity::from_attributes(&renamed).is_none());
    }
}
