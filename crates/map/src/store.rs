//! Writing and reading a map file.
//!
//! [`MapWriter`] creates a new file, writes its schema, and then stores places,
//! edges and the vocabulary in transactions of [`BATCH`] places; nothing it
//! wrote loads until [`MapWriter::finish`] marks the map complete in the last
//! transaction. A build that is killed, or a writer dropped without `finish`,
//! leaves a file that [`Map::open`] refuses as incomplete.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use cataglyph_core::stability::StabilityModel;
use cataglyph_core::{Bearing, Feature, PlaceId, Pose2, Signature, Strength, Strip, StripSpec};
use cataglyph_planner::{PlanError, Planner};
use rusqlite::{params, Connection, OpenFlags};

use crate::records::{Edge, NewPlace, Place, Provenance, StoredVocabulary};
use crate::schema::{self, keys, sqlite_error};
use crate::{blob, MapError};

/// Places per transaction while building.
pub const BATCH: usize = 64;

/// Builds a new map file.
pub struct MapWriter {
    conn: Connection,
    path: PathBuf,
    places: u32,
    features: u64,
    in_batch: usize,
    descriptor_length: Option<usize>,
}

/// An error unless `v` is a finite number.
fn finite(v: f64, what: &str) -> Result<f64, MapError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(MapError::Invalid(format!("{what} is not a finite number")))
    }
}

impl MapWriter {
    /// Creates the map file at `path` (which must not exist) with its schema
    /// and provenance, marked as being built.
    pub fn create(path: impl AsRef<Path>, provenance: &Provenance) -> Result<Self, MapError> {
        let path = path.as_ref().to_path_buf();
        if path.exists() {
            return Err(MapError::Exists(path));
        }
        let flags = OpenFlags::SQLITE_OPEN_READ_WRITE
            | OpenFlags::SQLITE_OPEN_CREATE
            | OpenFlags::SQLITE_OPEN_NO_MUTEX;
        let conn =
            Connection::open_with_flags(&path, flags).map_err(|source| MapError::Create {
                path: path.clone(),
                source,
            })?;
        conn.pragma_update(None, "foreign_keys", true)?;
        conn.pragma_update(None, "application_id", schema::APPLICATION_ID)?;
        conn.execute_batch("BEGIN")?;
        conn.execute_batch(schema::CREATE_TABLES)?;
        let parameters = serde_json::to_string(&provenance.parameters)?;
        let writer = format!("cataglyph-map {}", env!("CARGO_PKG_VERSION"));
        for (k, v) in [
            (keys::SCHEMA_VERSION, schema::SCHEMA_VERSION.to_string()),
            (keys::STATE, schema::BUILDING.to_string()),
            (keys::DETECTOR, provenance.detector.clone()),
            (keys::PARAMETERS, parameters),
            (keys::WRITER, writer),
        ] {
            conn.execute(
                "INSERT INTO meta (key, value) VALUES (?1, ?2)",
                params![k, v],
            )?;
        }
        conn.execute_batch("COMMIT; BEGIN")?;
        Ok(Self {
            conn,
            path,
            places: 0,
            features: 0,
            in_batch: 0,
            descriptor_length: None,
        })
    }

    /// The file being written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Adds a place and its features; returns its id (0, 1, 2, ... in order).
    /// An error for an empty or repeated name, a non-finite number, an
    /// elevation outside [-pi/2, pi/2], a negative scale, or a descriptor whose
    /// length differs from the map's first.
    pub fn add_place(&mut self, place: &NewPlace) -> Result<PlaceId, MapError> {
        if place.name.is_empty() {
            return Err(MapError::Invalid("a place needs a name".into()));
        }
        let pose = match &place.pose {
            Some(p) => Some((
                finite(p.x, "pose x")?,
                finite(p.y, "pose y")?,
                finite(p.heading, "pose heading")?,
            )),
            None => None,
        };
        let compass = place
            .compass
            .map(|c| finite(c, "compass heading"))
            .transpose()?;
        // The map's descriptor length, or this place's first if it is the first.
        let mut length = self.descriptor_length;
        for f in &place.features {
            finite(f.bearing.azimuth, "an azimuth")?;
            let e = finite(f.bearing.elevation, "an elevation")?;
            if e.abs() > std::f64::consts::FRAC_PI_2 {
                return Err(MapError::Invalid(format!(
                    "elevation {e} is beyond the pole"
                )));
            }
            if finite(f.scale, "a scale")? < 0.0 {
                return Err(MapError::Invalid("a feature has a negative scale".into()));
            }
            if let Some(st) = &f.strength {
                if !(st.contrast.is_finite() && st.contrast >= 0.0 && st.response.is_finite()) {
                    return Err(MapError::Invalid(format!(
                        "a feature's strength ({}, {}) is not a contrast of at least 0 and a finite response",
                        st.contrast, st.response
                    )));
                }
            }
            if let Some(d) = &f.descriptor {
                if d.0.is_empty() || !d.0.iter().all(|v| v.is_finite()) {
                    return Err(MapError::Invalid(
                        "a descriptor is empty or not finite".into(),
                    ));
                }
                let expected = *length.get_or_insert(d.0.len());
                if d.0.len() != expected {
                    return Err(MapError::Invalid(format!(
                        "a descriptor of {} values in a map of {expected}",
                        d.0.len()
                    )));
                }
            }
        }
        let id = PlaceId(self.places);
        // A savepoint per place: a place that fails half-way leaves nothing.
        self.conn.execute_batch("SAVEPOINT place")?;
        if let Err(e) = self.insert_place(id, place, pose, compass) {
            self.conn
                .execute_batch("ROLLBACK TO place; RELEASE place")?;
            return Err(e);
        }
        self.conn.execute_batch("RELEASE place")?;
        if self.descriptor_length.is_none() {
            self.descriptor_length = length;
        }
        self.places += 1;
        self.features += place.features.len() as u64;
        self.in_batch += 1;
        if self.in_batch >= BATCH {
            self.conn.execute_batch("COMMIT; BEGIN")?;
            self.in_batch = 0;
        }
        Ok(id)
    }

    /// The rows of one place, inside the savepoint of [`MapWriter::add_place`].
    fn insert_place(
        &self,
        id: PlaceId,
        place: &NewPlace,
        pose: Option<(f64, f64, f64)>,
        compass: Option<f64>,
    ) -> Result<(), MapError> {
        self.conn
            .execute(
                "INSERT INTO places (id, name, x, y, heading, compass, image) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7)",
                params![id.0, place.name, pose.map(|p| p.0), pose.map(|p| p.1), pose.map(|p| p.2), compass, place.image],
            )
            .map_err(|e| match e.sqlite_error_code() {
                Some(rusqlite::ErrorCode::ConstraintViolation) => {
                    MapError::Invalid(format!("two places are named '{}'", place.name))
                }
                _ => MapError::Sqlite(e),
            })?;
        let mut insert = self.conn.prepare_cached(
            "INSERT INTO features (place, idx, azimuth, elevation, scale, descriptor) VALUES (?1, ?2, ?3, ?4, ?5, ?6)",
        )?;
        for (i, f) in place.features.iter().enumerate() {
            let d = f.descriptor.as_ref().map(blob::encode);
            insert.execute(params![
                id.0,
                i as i64,
                f.bearing.azimuth,
                f.bearing.elevation,
                f.scale,
                d
            ])?;
        }
        if place.features.iter().any(|f| f.strength.is_some()) {
            if !has_table(&self.conn, "strengths")? {
                self.conn.execute_batch(schema::CREATE_STRENGTHS)?;
            }
            let mut insert = self.conn.prepare_cached(
                "INSERT INTO strengths (place, idx, contrast, response) VALUES (?1, ?2, ?3, ?4)",
            )?;
            for (i, f) in place.features.iter().enumerate() {
                if let Some(st) = &f.strength {
                    insert.execute(params![id.0, i as i64, st.contrast, st.response])?;
                }
            }
        }
        if let Some(t) = &place.truth {
            let (x, y, heading) = (
                finite(t.x, "true x")?,
                finite(t.y, "true y")?,
                finite(t.heading, "true heading")?,
            );
            if !has_table(&self.conn, "truths")? {
                self.conn.execute_batch(schema::CREATE_TRUTHS)?;
            }
            self.conn.execute(
                "INSERT INTO truths (place, x, y, heading) VALUES (?1, ?2, ?3, ?4)",
                params![id.0, x, y, heading],
            )?;
        }
        if let Some(strip) = &place.strip {
            let spec = strip.spec();
            self.conn.execute(
                "INSERT INTO strips (place, columns, rows, top_deg, bottom_deg, cells) VALUES (?1, ?2, ?3, ?4, ?5, ?6)",
                params![id.0, spec.columns, spec.rows, spec.top_deg, spec.bottom_deg, strip.to_bytes()],
            )?;
        }
        Ok(())
    }

    /// Adds an edge between two places already added; an error for a loop,
    /// an unknown place, a repeated edge or a negative or non-finite weight.
    pub fn add_edge(
        &mut self,
        a: PlaceId,
        b: PlaceId,
        weight: Option<f64>,
    ) -> Result<(), MapError> {
        if a == b {
            return Err(MapError::Invalid(format!(
                "an edge from place {a} to itself"
            )));
        }
        if a.max(b).0 >= self.places {
            return Err(MapError::Invalid(format!(
                "an edge to place {}, which is not in the map",
                a.max(b)
            )));
        }
        if let Some(w) = weight {
            if finite(w, "an edge weight")? < 0.0 {
                return Err(MapError::Invalid("a negative edge weight".into()));
            }
        }
        let (lo, hi) = (a.min(b), a.max(b));
        self.conn
            .execute(
                "INSERT INTO edges (a, b, weight) VALUES (?1, ?2, ?3)",
                params![lo.0, hi.0, weight],
            )
            .map_err(|e| match e.sqlite_error_code() {
                Some(rusqlite::ErrorCode::ConstraintViolation) => {
                    MapError::Invalid(format!("the edge {lo}-{hi} twice"))
                }
                _ => MapError::Sqlite(e),
            })?;
        Ok(())
    }

    /// Marks the features of the place `place` (added before) stable or
    /// not, one mark per feature in their order (replacing marks made
    /// before). An error for an unknown place, a count of marks that is not
    /// the place's feature count, or a feature without a strength (the
    /// stability model learns from the strengths).
    pub fn set_stability(&mut self, place: PlaceId, stable: &[bool]) -> Result<(), MapError> {
        if place.0 >= self.places {
            return Err(MapError::Invalid(format!(
                "stability marks for place {place}, which is not in the map"
            )));
        }
        let features: i64 = self.conn.query_row(
            "SELECT count(*) FROM features WHERE place = ?1",
            [place.0],
            |r| r.get(0),
        )?;
        if features != stable.len() as i64 {
            return Err(MapError::Invalid(format!(
                "{} stability marks for place {place} of {features} features",
                stable.len()
            )));
        }
        let with_strength: i64 = if has_table(&self.conn, "strengths")? {
            self.conn.query_row(
                "SELECT count(*) FROM strengths WHERE place = ?1",
                [place.0],
                |r| r.get(0),
            )?
        } else {
            0
        };
        if with_strength != features {
            return Err(MapError::Invalid(format!(
                "place {place} has {with_strength} of {features} features with a strength: stability marks need them all"
            )));
        }
        let mut update = self
            .conn
            .prepare_cached("UPDATE strengths SET stable = ?3 WHERE place = ?1 AND idx = ?2")?;
        for (i, &m) in stable.iter().enumerate() {
            update.execute(params![place.0, i as i64, i64::from(m)])?;
        }
        Ok(())
    }

    /// Stores the model that predicts a feature's stability mark from its
    /// attributes (replacing one stored before); an error for a model that
    /// does not validate.
    pub fn set_stability_model(&mut self, model: &StabilityModel) -> Result<(), MapError> {
        model
            .validate()
            .map_err(|e| MapError::Invalid(e.to_string()))?;
        let text = serde_json::to_string(model)
            .map_err(|e| MapError::Invalid(format!("the stability model: {e}")))?;
        self.conn.execute(
            "INSERT OR REPLACE INTO meta (key, value) VALUES (?1, ?2)",
            params![keys::STABILITY_MODEL, text],
        )?;
        Ok(())
    }

    /// Stores the map's vocabulary (replacing one stored before).
    pub fn set_vocabulary(&mut self, vocabulary: &StoredVocabulary) -> Result<(), MapError> {
        if vocabulary.format.is_empty() {
            return Err(MapError::Invalid("a vocabulary needs a format name".into()));
        }
        let words = i64::try_from(vocabulary.words)
            .map_err(|_| MapError::Invalid("too many words".into()))?;
        self.conn.execute(
            "INSERT OR REPLACE INTO vocabulary (id, format, words, data) VALUES (1, ?1, ?2, ?3)",
            params![vocabulary.format, words, vocabulary.data],
        )?;
        Ok(())
    }

    /// Commits the last transaction and marks the map complete: only now does
    /// it load.
    pub fn finish(self) -> Result<PathBuf, MapError> {
        for (k, v) in [
            (keys::PLACES, self.places.to_string()),
            (keys::FEATURES, self.features.to_string()),
            (keys::STATE, schema::COMPLETE.to_string()),
        ] {
            self.conn.execute(
                "INSERT OR REPLACE INTO meta (key, value) VALUES (?1, ?2)",
                params![k, v],
            )?;
        }
        self.conn.execute_batch("COMMIT")?;
        Ok(self.path)
    }
}

/// A loaded map.
#[derive(Debug, Clone, PartialEq)]
pub struct Map {
    path: PathBuf,
    schema_version: u32,
    provenance: Provenance,
    places: Vec<Place>,
    edges: Vec<Edge>,
    vocabulary: Option<StoredVocabulary>,
    stability_model: Option<StabilityModel>,
}

impl Map {
    /// Opens and loads a map: checks that the file is a Cataglyph map, intact
    /// (SQLite's quick check), of a schema version this build reads, and
    /// complete, then validates every value it loads.
    pub fn open(path: impl AsRef<Path>) -> Result<Self, MapError> {
        let path = path.as_ref().to_path_buf();
        if !path.is_file() {
            return Err(MapError::NotFound(path));
        }
        schema::check_header(&path)?;
        // Read-write without create, so that SQLite can roll back the journal a
        // killed build left; it falls back to read-only on a protected file.
        let flags = OpenFlags::SQLITE_OPEN_READ_WRITE | OpenFlags::SQLITE_OPEN_NO_MUTEX;
        let conn = Connection::open_with_flags(&path, flags).map_err(|e| sqlite_error(e, &path))?;
        let version = schema::check_open(&conn, &path)?;
        load(&conn, &path, version).map_err(|e| match e {
            MapError::Sqlite(e) => sqlite_error(e, &path),
            other => other,
        })
    }

    /// The file the map was read from.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The schema version of the file (older files load: see
    /// [`crate::schema::SCHEMA_VERSION`]).
    pub fn schema_version(&self) -> u32 {
        self.schema_version
    }

    /// How the map was made.
    pub fn provenance(&self) -> &Provenance {
        &self.provenance
    }

    /// Every place, by id.
    pub fn places(&self) -> &[Place] {
        &self.places
    }

    /// The place with an id.
    pub fn place(&self, id: PlaceId) -> Option<&Place> {
        self.places
            .binary_search_by_key(&id, |p| p.id)
            .ok()
            .map(|i| &self.places[i])
    }

    /// The edges of the place graph.
    pub fn edges(&self) -> &[Edge] {
        &self.edges
    }

    /// The stored vocabulary, if the map has one.
    pub fn vocabulary(&self) -> Option<&StoredVocabulary> {
        self.vocabulary.as_ref()
    }

    /// The model that predicts a feature's stability from its attributes,
    /// if the map has one (maps built before stability marks have none).
    /// It is stored as built: check it with
    /// [`StabilityModel::validate`] before use.
    pub fn stability_model(&self) -> Option<&StabilityModel> {
        self.stability_model.as_ref()
    }

    /// The place graph of the map, for planning and for the neighbours of a
    /// place: the planner over its places and edges (an edge stored without
    /// a weight weighs the distance between posed places, else 1). An error
    /// only for what the planner refuses and a map that passed its checks on
    /// open cannot hold (two places of one name, say).
    pub fn place_graph(&self) -> Result<Planner, PlanError> {
        Planner::new(
            self.places.iter().map(|p| (p.id, p.name.clone(), p.pose)),
            self.edges.iter().map(|e| (e.a, e.b, e.weight)),
        )
    }

    /// Every place's signature, for localisation.
    pub fn signatures(&self) -> Vec<Signature> {
        self.places.iter().map(Place::signature).collect()
    }
}

fn load(conn: &Connection, path: &Path, version: u32) -> Result<Map, MapError> {
    let corrupt = |detail: String| MapError::Corrupt {
        path: path.to_path_buf(),
        detail,
    };
    let detector = schema::meta(conn, keys::DETECTOR)?
        .ok_or_else(|| corrupt("no detector recorded".into()))?;
    let parameters = schema::meta(conn, keys::PARAMETERS)?.unwrap_or_else(|| "null".into());
    let parameters =
        serde_json::from_str(&parameters).map_err(|e| corrupt(format!("parameters: {e}")))?;
    let count = |key| -> Result<u64, MapError> {
        schema::meta(conn, key)?
            .and_then(|v| v.parse().ok())
            .ok_or_else(|| corrupt(format!("no valid {key}")))
    };
    let (place_count, feature_count) = (count(keys::PLACES)?, count(keys::FEATURES)?);

    let mut places = Vec::new();
    let mut stmt =
        conn.prepare("SELECT id, name, x, y, heading, compass, image FROM places ORDER BY id")?;
    let mut rows = stmt.query([])?;
    while let Some(r) = rows.next()? {
        let id: i64 = r.get(0)?;
        let id = PlaceId(u32::try_from(id).map_err(|_| corrupt(format!("place id {id}")))?);
        let xyh: (Option<f64>, Option<f64>, Option<f64>) = (r.get(2)?, r.get(3)?, r.get(4)?);
        let pose = match xyh {
            (Some(x), Some(y), Some(h)) if x.is_finite() && y.is_finite() && h.is_finite() => {
                Some(Pose2::new(x, y, h))
            }
            (None, None, None) => None,
            _ => {
                return Err(corrupt(format!(
                    "place {id} has a partial or non-finite pose"
                )))
            }
        };
        let compass: Option<f64> = r.get(5)?;
        if compass.is_some_and(|c| !c.is_finite()) {
            return Err(corrupt(format!(
                "place {id} has a non-finite compass heading"
            )));
        }
        places.push(Place {
            id,
            name: r.get(1)?,
            pose,
            compass,
            image: r.get(6)?,
            features: Vec::new(),
            strip: None,
            truth: None,
            stable: None,
        });
    }
    drop(rows);
    let index: HashMap<PlaceId, usize> =
        places.iter().enumerate().map(|(i, p)| (p.id, i)).collect();

    let mut stmt =
        conn.prepare("SELECT place, idx, azimuth, elevation, scale, descriptor FROM features ORDER BY place, idx")?;
    let mut rows = stmt.query([])?;
    let mut features = 0u64;
    while let Some(r) = rows.next()? {
        let place: i64 = r.get(0)?;
        let idx: i64 = r.get(1)?;
        let owner = owner(&index, place, "a feature", &corrupt)?;
        let list = &mut places[owner].features;
        if idx != list.len() as i64 {
            return Err(corrupt(format!(
                "place {place} has a gap in its features at {idx}"
            )));
        }
        let (az, el, scale): (f64, f64, f64) = (r.get(2)?, r.get(3)?, r.get(4)?);
        if !(az.is_finite()
            && el.is_finite()
            && el.abs() <= std::f64::consts::FRAC_PI_2
            && scale.is_finite()
            && scale >= 0.0)
        {
            return Err(corrupt(format!(
                "feature {idx} of place {place} has an invalid bearing or scale"
            )));
        }
        let descriptor = r
            .get_ref(5)?
            .as_blob_or_null()
            .map_err(|_| {
                corrupt(format!(
                    "feature {idx} of place {place}: the descriptor is not a blob"
                ))
            })?
            .map(blob::decode)
            .transpose()
            .map_err(|e| corrupt(format!("feature {idx} of place {place}: {e}")))?;
        list.push(Feature {
            bearing: Bearing::new(az, el),
            scale,
            descriptor,
            strength: None,
        });
        features += 1;
    }
    drop(rows);
    if places.len() as u64 != place_count || features != feature_count {
        return Err(corrupt(format!(
            "{} places and {features} features where the map records {place_count} and {feature_count}",
            places.len()
        )));
    }

    if version >= schema::STRIPS_SINCE {
        load_strips(conn, &index, &mut places, &corrupt)?;
    }
    load_truths(conn, &index, &mut places, &corrupt)?;
    load_strengths(conn, &index, &mut places, &corrupt)?;
    let stability_model = schema::meta(conn, keys::STABILITY_MODEL)?
        .map(|text| {
            serde_json::from_str::<StabilityModel>(&text)
                .map_err(|e| corrupt(format!("the stability model: {e}")))
        })
        .transpose()?;

    let mut stmt = conn.prepare("SELECT a, b, weight FROM edges ORDER BY a, b")?;
    let mut rows = stmt.query([])?;
    let mut edges = Vec::new();
    while let Some(r) = rows.next()? {
        let (a, b, weight): (i64, i64, Option<f64>) = (r.get(0)?, r.get(1)?, r.get(2)?);
        let known = |v: i64| {
            u32::try_from(v)
                .ok()
                .map(PlaceId)
                .filter(|v| index.contains_key(v))
        };
        match (known(a), known(b)) {
            (Some(a), Some(b)) if a < b && weight.is_none_or(|w| w.is_finite() && w >= 0.0) => {
                edges.push(Edge { a, b, weight })
            }
            _ => return Err(corrupt(format!("the edge {a}-{b} is invalid"))),
        }
    }
    drop(rows);

    let vocabulary = conn
        .query_row(
            "SELECT format, words, data FROM vocabulary WHERE id = 1",
            [],
            |r| {
                Ok((
                    r.get::<_, String>(0)?,
                    r.get::<_, i64>(1)?,
                    r.get::<_, Vec<u8>>(2)?,
                ))
            },
        )
        .map(Some)
        .or_else(|e| match e {
            rusqlite::Error::QueryReturnedNoRows => Ok(None),
            e => Err(e),
        })?
        .map(|(format, words, data)| {
            u64::try_from(words)
                .map(|words| StoredVocabulary {
                    format,
                    words,
                    data,
                })
                .map_err(|_| corrupt(format!("a vocabulary of {words} words")))
        })
        .transpose()?;

    Ok(Map {
        path: path.to_path_buf(),
        schema_version: version,
        provenance: Provenance {
            detector,
            parameters,
        },
        places,
        edges,
        vocabulary,
        stability_model,
    })
}

/// The strengths and stability marks of the optional `strengths` table into
/// the places' features, if the map has one. A place's marks are kept only
/// when every one of its features has one.
fn load_strengths(
    conn: &Connection,
    index: &HashMap<PlaceId, usize>,
    places: &mut [Place],
    corrupt: &dyn Fn(String) -> MapError,
) -> Result<(), MapError> {
    if !has_table(conn, "strengths")? {
        return Ok(());
    }
    let mut marks: Vec<Vec<Option<bool>>> = places
        .iter()
        .map(|p| vec![None; p.features.len()])
        .collect();
    let mut stmt = conn.prepare(
        "SELECT place, idx, contrast, response, stable FROM strengths ORDER BY place, idx",
    )?;
    let mut rows = stmt.query([])?;
    while let Some(r) = rows.next()? {
        let place: i64 = r.get(0)?;
        let idx: i64 = r.get(1)?;
        let owner = owner(index, place, "a strength", corrupt)?;
        let feature = usize::try_from(idx)
            .ok()
            .filter(|&i| i < places[owner].features.len())
            .ok_or_else(|| {
                corrupt(format!(
                    "a strength of feature {idx} of place {place}, which does not exist"
                ))
            })?;
        let (contrast, response): (f64, f64) = (r.get(2)?, r.get(3)?);
        if !(contrast.is_finite() && contrast >= 0.0 && response.is_finite()) {
            return Err(corrupt(format!(
                "feature {idx} of place {place} has an invalid strength"
            )));
        }
        places[owner].features[feature].strength = Some(Strength { contrast, response });
        let stable: Option<i64> = r.get(4)?;
        marks[owner][feature] = match stable {
            None => None,
            Some(0) => Some(false),
            Some(1) => Some(true),
            Some(v) => {
                return Err(corrupt(format!(
                    "feature {idx} of place {place} has the stability mark {v}"
                )))
            }
        };
    }
    for (p, m) in places.iter_mut().zip(marks) {
        p.stable = m.into_iter().collect();
    }
    Ok(())
}

/// The strips of a map of schema version 2 or later into its places.
fn load_strips(
    conn: &Connection,
    index: &HashMap<PlaceId, usize>,
    places: &mut [Place],
    corrupt: &dyn Fn(String) -> MapError,
) -> Result<(), MapError> {
    let mut stmt = conn.prepare(
        "SELECT place, columns, rows, top_deg, bottom_deg, cells FROM strips ORDER BY place",
    )?;
    let mut rows = stmt.query([])?;
    while let Some(r) = rows.next()? {
        let place: i64 = r.get(0)?;
        let owner = owner(index, place, "a strip", corrupt)?;
        let (columns, rows_): (i64, i64) = (r.get(1)?, r.get(2)?);
        let dims = u32::try_from(columns).ok().zip(u32::try_from(rows_).ok());
        let (columns, rows_) = dims
            .ok_or_else(|| corrupt(format!("the strip of place {place} is {columns} x {rows_}")))?;
        let spec = StripSpec {
            columns,
            rows: rows_,
            top_deg: r.get(3)?,
            bottom_deg: r.get(4)?,
        };
        let cells = r
            .get_ref(5)?
            .as_blob()
            .map_err(|_| corrupt(format!("the strip of place {place} is not a blob")))?;
        let strip = Strip::from_bytes(spec, cells)
            .map_err(|e| corrupt(format!("the strip of place {place}: {e}")))?;
        places[owner].strip = Some(strip);
    }
    Ok(())
}

/// The index of the place `place` that a row of `what` belongs to.
fn owner(
    index: &HashMap<PlaceId, usize>,
    place: i64,
    what: &str,
    corrupt: &dyn Fn(String) -> MapError,
) -> Result<usize, MapError> {
    u32::try_from(place)
        .ok()
        .and_then(|p| index.get(&PlaceId(p)).copied())
        .ok_or_else(|| corrupt(format!("{what} of place {place}, which does not exist")))
}

/// Whether the map has the table `name`.
fn has_table(conn: &Connection, name: &str) -> Result<bool, MapError> {
    Ok(conn.query_row(
        "SELECT count(*) > 0 FROM sqlite_master WHERE type = 'table' AND name = ?1",
        [name],
        |r| r.get(0),
    )?)
}

/// The true poses of the optional `truths` table, if the map has one.
fn load_truths(
    conn: &Connection,
    index: &HashMap<PlaceId, usize>,
    places: &mut [Place],
    corrupt: &dyn Fn(String) -> MapError,
) -> Result<(), MapError> {
    if !has_table(conn, "truths")? {
        return Ok(());
    }
    let mut stmt = conn.prepare("SELECT place, x, y, heading FROM truths ORDER BY place")?;
    let mut rows = stmt.query([])?;
    while let Some(r) = rows.next()? {
        let place: i64 = r.get(0)?;
        let owner = owner(index, place, "a true pose", corrupt)?;
        let (x, y, heading): (f64, f64, f64) = (r.get(1)?, r.get(2)?, r.get(3)?);
        if !(x.is_finite() && y.is_finite() && heading.is_finite()) {
            return Err(corrupt(format!(
                "the true pose of place {place} is not finite"
            )));
        }
        places[owner].truth = Some(Pose2::new(x, y, heading));
    }
    Ok(())
}
