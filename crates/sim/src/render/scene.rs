//! A world made ready to render: textures loaded, shading per face worked out,
//! and the ray caster that finds what a ray from the camera hits first.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::texture::Texture;
use super::world::{Block, Surface, World, WorldError};

/// Where texture files are looked for, in order.
#[derive(Debug, Clone, Default)]
pub struct TextureSearch {
    /// Folders tried in order.
    pub dirs: Vec<PathBuf>,
}

impl TextureSearch {
    /// The usual search: the world file's folder (if any), then the data folder's
    /// `textures/` (see [`cataglyph_core::data::data_dir`]).
    pub fn standard(world_dir: Option<&Path>) -> Self {
        let mut dirs: Vec<PathBuf> = world_dir.map(Path::to_path_buf).into_iter().collect();
        if let Some(d) = cataglyph_core::data::data_dir() {
            dirs.push(d.join("textures"));
        }
        Self { dirs }
    }

    fn find(&self, name: &str) -> Option<PathBuf> {
        let p = Path::new(name);
        if p.is_absolute() {
            return p.is_file().then(|| p.to_path_buf());
        }
        self.dirs.iter().map(|d| d.join(p)).find(|c| c.is_file())
    }
}

/// How one face looks once loaded: grey or texture, and its light factor.
#[derive(Debug, Clone)]
pub(crate) struct Material {
    albedo: Albedo,
    shade: f32,
}

#[derive(Debug, Clone)]
enum Albedo {
    Flat(f32),
    Texture {
        texture: Arc<Texture>,
        texels_per_metre: f64,
        offset: [f64; 2],
    },
}

impl Material {
    /// The grey seen at surface coordinates (u, v) metres, for a footprint of
    /// `footprint` metres.
    #[inline]
    pub(crate) fn grey(&self, u: f64, v: f64, footprint: f64) -> f32 {
        let a = match &self.albedo {
            Albedo::Flat(g) => *g,
            Albedo::Texture {
                texture,
                texels_per_metre: k,
                offset,
            } => {
                // v grows upwards on walls; image rows grow downwards.
                texture.sample((u + offset[0]) * k, (offset[1] - v) * k, footprint * k)
            }
        };
        a * self.shade
    }
}

/// What a ray hits.
pub(crate) struct Hit<'a> {
    /// Distance along the ray in units of the ray's direction vector.
    pub t: f64,
    pub material: &'a Material,
    /// Surface coordinates, metres.
    pub u: f64,
    pub v: f64,
    /// The surface's unit normal.
    pub normal: Vector3<f64>,
}

#[derive(Debug, Clone)]
struct SceneBox {
    name: String,
    center: [f64; 2],
    cos: f64,
    sin: f64,
    half: [f64; 2],
    z0: f64,
    z1: f64,
    /// front (+x), back (-x), left (+y), right (-y), top, bottom.
    faces: [Material; 6],
}

impl SceneBox {
    fn to_local(&self, p: &Vector3<f64>) -> Vector3<f64> {
        let (dx, dy) = (p.x - self.center[0], p.y - self.center[1]);
        Vector3::new(
            self.cos * dx + self.sin * dy,
            -self.sin * dx + self.cos * dy,
            p.z,
        )
    }

    fn contains(&self, p: &Vector3<f64>) -> bool {
        let l = self.to_local(p);
        l.x.abs() < self.half[0] && l.y.abs() < self.half[1] && l.z > self.z0 && l.z < self.z1
    }

    /// Slab test in the box's frame; the entry face, from outside only.
    #[inline]
    fn intersect(&self, o: &Vector3<f64>, d: &Vector3<f64>) -> Option<(f64, usize, f64, f64)> {
        let ol = self.to_local(o);
        let dl = Vector3::new(
            self.cos * d.x + self.sin * d.y,
            -self.sin * d.x + self.cos * d.y,
            d.z,
        );
        let lo = [-self.half[0], -self.half[1], self.z0];
        let hi = [self.half[0], self.half[1], self.z1];
        let (mut t_near, mut t_far, mut axis) = (f64::NEG_INFINITY, f64::INFINITY, 0usize);
        for k in 0..3 {
            if dl[k] == 0.0 {
                if ol[k] < lo[k] || ol[k] > hi[k] {
                    return None;
                }
                continue;
            }
            let inv = 1.0 / dl[k];
            let (mut t0, mut t1) = ((lo[k] - ol[k]) * inv, (hi[k] - ol[k]) * inv);
            if t0 > t1 {
                std::mem::swap(&mut t0, &mut t1);
            }
            if t0 > t_near {
                t_near = t0;
                axis = k;
            }
            t_far = t_far.min(t1);
            if t_near > t_far {
                return None;
            }
        }
        if t_near <= 1e-9 {
            return None;
        }
        let p = ol + dl * t_near;
        // Face index and its (u, v): u runs along the face, v upwards (or along y
        // on the top and bottom).
        let (face, u, v) = match (axis, dl[axis] < 0.0) {
            (0, true) => (0, p.y + self.half[1], p.z - self.z0),
            (0, false) => (1, self.half[1] - p.y, p.z - self.z0),
            (1, true) => (2, self.half[0] - p.x, p.z - self.z0),
            (1, false) => (3, p.x + self.half[0], p.z - self.z0),
            (_, true) => (4, p.x + self.half[0], p.y + self.half[1]),
            (_, false) => (5, p.x + self.half[0], p.y + self.half[1]),
        };
        Some((t_near, face, u, v))
    }

    fn normal(&self, face: usize) -> Vector3<f64> {
        let (c, s) = (self.cos, self.sin);
        match face {
            0 => Vector3::new(c, s, 0.0),
            1 => Vector3::new(-c, -s, 0.0),
            2 => Vector3::new(-s, c, 0.0),
            3 => Vector3::new(s, -c, 0.0),
            4 => Vector3::z(),
            _ => -Vector3::z(),
        }
    }
}

/// A world ready to render.
#[derive(Debug, Clone)]
pub struct Scene {
    /// The world's name.
    pub name: String,
    size: [f64; 3],
    /// south, east, north, west, floor, ceiling.
    planes: [Material; 6],
    boxes: Vec<SceneBox>,
}

const PLANE_NORMALS: [[f64; 3]; 6] = [
    [0.0, 1.0, 0.0],
    [-1.0, 0.0, 0.0],
    [0.0, -1.0, 0.0],
    [1.0, 0.0, 0.0],
    [0.0, 0.0, 1.0],
    [0.0, 0.0, -1.0],
];

impl Scene {
    /// Loads the textures of `world` (each file once) and prepares its faces.
    pub fn new(world: &World, search: &TextureSearch) -> Result<Self, WorldError> {
        world.validate()?;
        let mut cache: HashMap<PathBuf, Arc<Texture>> = HashMap::new();
        let mut rng = ChaCha8Rng::seed_from_u64(world.seed);
        let l = &world.lighting;
        let (az, el) = (l.azimuth_deg.to_radians(), l.elevation_deg.to_radians());
        let light = Vector3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin());
        let shade = |n: &Vector3<f64>| {
            (l.brightness * ((1.0 - l.directional) + l.directional * n.dot(&light).max(0.0))) as f32
        };
        let mut material = |s: &Surface, normal: Vector3<f64>| -> Result<Material, WorldError> {
            let albedo = match s {
                Surface::Color { color } => Albedo::Flat(*color as f32),
                Surface::Texture {
                    texture,
                    scale,
                    offset,
                } => {
                    let tex_err = |message: String| WorldError::Texture {
                        world: world.name.clone(),
                        texture: texture.clone(),
                        message,
                    };
                    let path = search.find(texture).ok_or_else(|| {
                        let dirs: Vec<String> = search
                            .dirs
                            .iter()
                            .map(|d| d.display().to_string())
                            .collect();
                        tex_err(format!(
                            "not found (looked in: {})",
                            if dirs.is_empty() {
                                "nowhere".into()
                            } else {
                                dirs.join(", ")
                            }
                        ))
                    })?;
                    let tex = match cache.get(&path) {
                        Some(t) => t.clone(),
                        None => {
                            let t = Arc::new(
                                Texture::load(&path)
                                    .map_err(|e| tex_err(format!("{}: {e}", path.display())))?,
                            );
                            cache.insert(path, t.clone());
                            t
                        }
                    };
                    // Drawn even when given, so one face's offset never shifts another's.
                    let drawn = [rng.gen_range(0.0..*scale), rng.gen_range(0.0..*scale)];
                    Albedo::Texture {
                        texels_per_metre: tex.size().0 as f64 / scale,
                        texture: tex,
                        offset: offset.unwrap_or(drawn),
                    }
                }
            };
            Ok(Material {
                albedo,
                shade: shade(&normal),
            })
        };
        let w = &world.walls;
        let plane_surfaces = [
            &w.south,
            &w.east,
            &w.north,
            &w.west,
            &world.floor,
            &world.ceiling,
        ];
        let mut planes = Vec::with_capacity(6);
        for (s, n) in plane_surfaces.into_iter().zip(PLANE_NORMALS) {
            planes.push(material(s, Vector3::from(n))?);
        }
        let mut boxes = Vec::with_capacity(world.boxes.len());
        for b in &world.boxes {
            boxes.push(scene_box(b, &mut material)?);
        }
        let r = world.room;
        Ok(Self {
            name: world.name.clone(),
            size: [r.width, r.length, r.height],
            planes: planes.try_into().expect("six planes"),
            boxes,
        })
    }

    /// Room size (width, length, height), metres.
    pub fn size(&self) -> [f64; 3] {
        self.size
    }

    /// Whether a camera at `p` is inside the room and outside every box; the
    /// error says where it is instead.
    pub fn check_eye(&self, p: &Vector3<f64>) -> Result<(), String> {
        let [w, l, h] = self.size;
        if !(p.x > 0.0 && p.x < w && p.y > 0.0 && p.y < l && p.z > 0.0 && p.z < h) {
            return Err(format!(
                "({:.3}, {:.3}, {:.3}) is outside the {w} x {l} x {h} m room of '{}'",
                p.x, p.y, p.z, self.name
            ));
        }
        if let Some(b) = self.boxes.iter().find(|b| b.contains(p)) {
            return Err(format!(
                "({:.3}, {:.3}, {:.3}) is inside box '{}'",
                p.x, p.y, p.z, b.name
            ));
        }
        Ok(())
    }

    /// For each box, the world azimuths it can cover seen from `eye`: the
    /// direction of its centre and the extent either side; `None` when the eye
    /// stands over or under it (any direction can meet it).
    pub(crate) fn box_spans(&self, eye: &Vector3<f64>) -> Vec<Option<(f64, f64, f64)>> {
        self.boxes
            .iter()
            .map(|b| {
                let l = b.to_local(eye);
                if l.x.abs() <= b.half[0] && l.y.abs() <= b.half[1] {
                    return None;
                }
                let centre = (b.center[1] - eye.y).atan2(b.center[0] - eye.x);
                let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
                for (sx, sy) in [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)] {
                    let (cx, cy) = (sx * b.half[0], sy * b.half[1]);
                    let wx = b.center[0] + b.cos * cx - b.sin * cy;
                    let wy = b.center[1] + b.sin * cx + b.cos * cy;
                    let a = cataglyph_core::angle::wrap_pi((wy - eye.y).atan2(wx - eye.x) - centre);
                    lo = lo.min(a);
                    hi = hi.max(a);
                }
                Some((centre, lo, hi))
            })
            .collect()
    }

    /// The boxes a ray of world azimuth `azimuth` can meet, given `box_spans`;
    /// `margin` widens each span (radians).
    pub(crate) fn boxes_towards(
        spans: &[Option<(f64, f64, f64)>],
        azimuth: f64,
        margin: f64,
    ) -> Vec<u16> {
        spans
            .iter()
            .enumerate()
            .filter(|(_, s)| match s {
                None => true,
                Some((centre, lo, hi)) => {
                    let a = cataglyph_core::angle::wrap_pi(azimuth - centre);
                    a >= lo - margin && a <= hi + margin
                }
            })
            .map(|(i, _)| i as u16)
            .collect()
    }

    /// The first surface hit by the ray `o + t d` (t > 0); `o` inside the room.
    /// Only the boxes in `boxes` are tried, all of them when `None`.
    #[inline]
    pub(crate) fn trace(
        &self,
        o: &Vector3<f64>,
        d: &Vector3<f64>,
        boxes: Option<&[u16]>,
    ) -> Option<Hit<'_>> {
        let [w, l, h] = self.size;
        let mut best_t = f64::INFINITY;
        let mut best_plane = usize::MAX;
        let axes = [
            (d.x, o.x, w, 1usize, 3usize),
            (d.y, o.y, l, 2, 0),
            (d.z, o.z, h, 5, 4),
        ];
        for (dk, ok, hi, plane_hi, plane_lo) in axes {
            if dk > 0.0 {
                let t = (hi - ok) / dk;
                if t < best_t {
                    best_t = t;
                    best_plane = plane_hi;
                }
            } else if dk < 0.0 {
                let t = -ok / dk;
                if t < best_t {
                    best_t = t;
                    best_plane = plane_lo;
                }
            }
        }
        if best_plane == usize::MAX {
            return None;
        }
        let mut best_box = None;
        let mut try_box = |i: usize| {
            if let Some((t, face, u, v)) = self.boxes[i].intersect(o, d) {
                if t < best_t {
                    best_t = t;
                    best_box = Some((i, face, u, v));
                }
            }
        };
        match boxes {
            Some(list) => list.iter().for_each(|&i| try_box(usize::from(i))),
            None => (0..self.boxes.len()).for_each(try_box),
        }
        if let Some((i, face, u, v)) = best_box {
            let b = &self.boxes[i];
            return Some(Hit {
                t: best_t,
                material: &b.faces[face],
                u,
                v,
                normal: b.normal(face),
            });
        }
        let p = o + d * best_t;
        let (u, v) = match best_plane {
            0 => (p.x, p.z),
            1 => (p.y, p.z),
            2 => (w - p.x, p.z),
            3 => (l - p.y, p.z),
            _ => (p.x, p.y),
        };
        Some(Hit {
            t: best_t,
            material: &self.planes[best_plane],
            u,
            v,
            normal: Vector3::from(PLANE_NORMALS[best_plane]),
        })
    }
}

fn scene_box(
    b: &Block,
    material: &mut impl FnMut(&Surface, Vector3<f64>) -> Result<Material, WorldError>,
) -> Result<SceneBox, WorldError> {
    let yaw = b.yaw_deg.to_radians();
    let mut sb = SceneBox {
        name: b.name.clone(),
        center: b.center,
        cos: yaw.cos(),
        sin: yaw.sin(),
        half: [b.size[0] / 2.0, b.size[1] / 2.0],
        z0: b.z,
        z1: b.z + b.size[2],
        faces: std::array::from_fn(|_| Material {
            albedo: Albedo::Flat(0.0),
            shade: 0.0,
        }),
    };
    let f = &b.faces;
    let surfaces = [
        f.front.as_ref().unwrap_or(&b.sides),
        f.back.as_ref().unwrap_or(&b.sides),
        f.left.as_ref().unwrap_or(&b.sides),
        f.right.as_ref().unwrap_or(&b.sides),
        &b.top,
        f.bottom.as_ref().unwrap_or(&b.sides),
    ];
    for (k, s) in surfaces.into_iter().enumerate() {
        sb.faces[k] = material(s, sb.normal(k))?;
    }
    Ok(sb)
}
