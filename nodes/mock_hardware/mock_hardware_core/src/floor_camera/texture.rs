//! The procedural floor (the scene the floor camera of paper sec. III looks at): an albedo map
//! on the floor plane z = 0 of the world, piecewise constant on 0.5 mm texels, generated
//! lazily in 64 mm x 64 mm chunks from a seed and kept in a bounded least-recently-used cache,
//! so a path of any length costs bounded memory and the same seed gives the same floor.
//!
//! Layers, in the order they are painted (each a pure function of the seed and the position):
//! 1. tile base albedo: per tile (terrazzo) or one print with a small batch shift per tile
//!    (vinyl), mottled by value noise on a 16 mm lattice (part of the print for vinyl);
//! 2. speckle: chips (terrazzo stone chips, vinyl flecks) on a 5 mm cell grid, 1-3 chips per cell,
//!    radius 0.4-1.8 mm, dark, light or mid; for vinyl the cell grid is in tile coordinates and
//!    keyed by the print, so every tile repeats it; chips are clipped to their tile;
//! 3. fine grain: one random value per texel (for vinyl half from the print, half from the
//!    wear layer, which does not repeat);
//! 4. grout lines between tiles (darker, with their own grain).

use std::collections::HashMap;

use super::config::{FloorStyle, FloorTextureConfig};

/// Texel edge (m): the scale the scene is defined at, half the default image pixel on the floor.
pub const TEXEL_M: f64 = 0.0005;
/// Texels per chunk edge (a power of two).
pub const CHUNK_TEXELS: i64 = 128;
const CHUNK_SHIFT: i64 = 7;
const CHUNK_MASK: i64 = CHUNK_TEXELS - 1;
const CHIP_CELL_M: f64 = 0.005;
const MOTTLE_LATTICE_TEXELS: i64 = 32;

/// splitmix64 finaliser: a fast, well-mixed 64-bit hash.
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Hash of a seed, a layer tag and two integer coordinates (one multiply-xor per input, one
/// finaliser: cheap enough for a per-texel call).
fn hash3(seed: u64, tag: u64, a: i64, b: i64) -> u64 {
    mix(seed.wrapping_mul(0xD6E8_FEB8_6659_FD93)
        ^ tag.wrapping_mul(0xA24B_AED4_963E_E407)
        ^ (a as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ (b as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F))
}

/// A uniform number in [0, 1) from 24 bits of `h` starting at bit `shift`.
fn unit(h: u64, shift: u32) -> f64 {
    ((h >> shift) & 0xFF_FFFF) as f64 / 16_777_216.0
}

/// One cached chunk.
struct Chunk {
    texels: Box<[u8]>,
    last_used: u64,
}

/// The floor's albedo map, generated lazily (module docs).
pub struct FloorTexture {
    cfg: FloorTextureConfig,
    chunks: HashMap<(i64, i64), Chunk>,
    clock: u64,
    generated: u64,
}

/// The chunks covering a texel rectangle, borrowed for one frame: texel lookups without hashing.
pub struct TexelWindow<'a> {
    chunks: Vec<&'a [u8]>,
    /// First chunk column and row.
    chunk_x0: i64,
    chunk_y0: i64,
    /// Chunks per row.
    nx: usize,
    ny: usize,
}

impl TexelWindow<'_> {
    /// Texel origin (global texel coordinates of the window's first texel).
    pub fn origin_texels(&self) -> (i64, i64) {
        (self.chunk_x0 * CHUNK_TEXELS, self.chunk_y0 * CHUNK_TEXELS)
    }

    /// Size in texels.
    pub fn size_texels(&self) -> (i64, i64) {
        (self.nx as i64 * CHUNK_TEXELS, self.ny as i64 * CHUNK_TEXELS)
    }

    /// Copies the window into one row-major buffer (`size_texels().0` texels per row), so a
    /// texel is one index away instead of a chunk lookup.
    pub fn copy_into(&self, buf: &mut Vec<u8>) {
        let n = CHUNK_TEXELS as usize;
        let stride = self.nx * n;
        buf.clear();
        buf.resize(stride * self.ny * n, 0);
        for (c, chunk) in self.chunks.iter().enumerate() {
            let (cx, cy) = (c % self.nx, c / self.nx);
            for (r, row) in chunk.chunks_exact(n).enumerate() {
                let start = (cy * n + r) * stride + cx * n;
                buf[start..start + n].copy_from_slice(row);
            }
        }
    }

    /// Albedo at a texel relative to the window origin; clamped to the window.
    #[inline]
    pub fn get(&self, tx: i64, ty: i64) -> u8 {
        let (w, h) = self.size_texels();
        let tx = tx.clamp(0, w - 1);
        let ty = ty.clamp(0, h - 1);
        let c = (ty >> CHUNK_SHIFT) as usize * self.nx + (tx >> CHUNK_SHIFT) as usize;
        self.chunks[c][((ty & CHUNK_MASK) * CHUNK_TEXELS + (tx & CHUNK_MASK)) as usize]
    }
}

impl FloorTexture {
    /// An empty cache over the floor of `cfg` (validated by the camera's config).
    pub fn new(cfg: FloorTextureConfig) -> Self {
        Self { cfg, chunks: HashMap::new(), clock: 0, generated: 0 }
    }

    /// Chunks in the cache now.
    pub fn cached_chunks(&self) -> usize {
        self.chunks.len()
    }

    /// Chunks generated so far (regenerations after eviction included).
    pub fn generated_chunks(&self) -> u64 {
        self.generated
    }

    /// The albedo of the texel containing the floor point (x, y) (m, world frame).
    pub fn albedo_at(&mut self, x_m: f64, y_m: f64) -> u8 {
        let tx = (x_m / TEXEL_M).floor() as i64;
        let ty = (y_m / TEXEL_M).floor() as i64;
        let w = self.window(tx, ty, tx, ty);
        let (ox, oy) = w.origin_texels();
        w.get(tx - ox, ty - oy)
    }

    /// The chunks covering global texels [tx0, tx1] x [ty0, ty1], generated if needed; the least
    /// recently used chunks outside it are dropped beyond `max_cached_chunks`.
    pub fn window(&mut self, tx0: i64, ty0: i64, tx1: i64, ty1: i64) -> TexelWindow<'_> {
        self.clock += 1;
        let (cx0, cy0) = (tx0.min(tx1) >> CHUNK_SHIFT, ty0.min(ty1) >> CHUNK_SHIFT);
        let (cx1, cy1) = (tx0.max(tx1) >> CHUNK_SHIFT, ty0.max(ty1) >> CHUNK_SHIFT);
        for cy in cy0..=cy1 {
            for cx in cx0..=cx1 {
                let clock = self.clock;
                if let Some(c) = self.chunks.get_mut(&(cx, cy)) {
                    c.last_used = clock;
                } else {
                    let texels = self.generate(cx, cy);
                    self.generated += 1;
                    self.chunks.insert((cx, cy), Chunk { texels, last_used: clock });
                }
            }
        }
        self.evict();
        let mut chunks = Vec::with_capacity(((cx1 - cx0 + 1) * (cy1 - cy0 + 1)) as usize);
        for cy in cy0..=cy1 {
            for cx in cx0..=cx1 {
                // Present: inserted above and never evicted in the same call (last_used = clock).
                if let Some(c) = self.chunks.get(&(cx, cy)) {
                    chunks.push(&c.texels[..]);
                }
            }
        }
        TexelWindow { chunks, chunk_x0: cx0, chunk_y0: cy0, nx: (cx1 - cx0 + 1) as usize, ny: (cy1 - cy0 + 1) as usize }
    }

    fn evict(&mut self) {
        while self.chunks.len() > self.cfg.max_cached_chunks {
            let oldest = self.chunks.iter().filter(|(_, c)| c.last_used < self.clock).min_by_key(|(_, c)| c.last_used);
            match oldest.map(|(k, _)| *k) {
                Some(k) => {
                    self.chunks.remove(&k);
                }
                None => break,
            }
        }
    }

    /// Paints chunk (cx, cy): texels [cx * 128, cx * 128 + 128) x the same in y.
    fn generate(&self, cx: i64, cy: i64) -> Box<[u8]> {
        let n = CHUNK_TEXELS as usize;
        let mut albedo = vec![0.0f32; n * n];
        let tx0 = cx * CHUNK_TEXELS;
        let ty0 = cy * CHUNK_TEXELS;
        self.paint_base(&mut albedo, tx0, ty0);
        self.paint_chips(&mut albedo, tx0, ty0);
        self.paint_grain_and_grout(&mut albedo, tx0, ty0);
        if self.cfg.plain_tile_fraction > 0.0 {
            self.flatten_plain_tiles(&mut albedo, tx0, ty0);
        }
        albedo.iter().map(|&a| a.round().clamp(0.0, 255.0) as u8).collect()
    }

    /// Layer 5 (a fault, `plain_tile_fraction`): on the texture-poor tiles, every texel's
    /// deviation from the print's mean albedo is scaled by `plain_tile_contrast`.
    fn flatten_plain_tiles(&self, albedo: &mut [f32], tx0: i64, ty0: i64) {
        let n = CHUNK_TEXELS as usize;
        let mean = if self.vinyl() { 146.0 } else { 132.0 };
        let contrast = self.cfg.plain_tile_contrast as f32;
        for j in 0..n {
            let (tile_y, _) = self.tile_of(ty0 + j as i64);
            for i in 0..n {
                let (tile_x, _) = self.tile_of(tx0 + i as i64);
                if unit(hash3(self.cfg.seed, 9, tile_x, tile_y), 0) < self.cfg.plain_tile_fraction {
                    let a = &mut albedo[j * n + i];
                    *a = mean + contrast * (*a - mean);
                }
            }
        }
    }

    fn tile_size_texels(&self) -> f64 {
        self.cfg.tile_size_m / TEXEL_M
    }

    /// Tile index and the texel's position in its tile (texels) along one axis.
    fn tile_of(&self, t: i64) -> (i64, f64) {
        let size = self.tile_size_texels();
        let c = t as f64 + 0.5;
        let i = (c / size).floor();
        (i as i64, c - i * size)
    }

    fn vinyl(&self) -> bool {
        self.cfg.style == FloorStyle::VinylPrint
    }

    /// Layer 1: tile base albedo + mottling (value noise, bilinear between lattice values).
    fn paint_base(&self, albedo: &mut [f32], tx0: i64, ty0: i64) {
        let n = CHUNK_TEXELS as usize;
        let seed = self.cfg.seed;
        let lattice = MOTTLE_LATTICE_TEXELS as f64;
        // The lattice corners of the last texel's cell (they change every 32 texels).
        type Cell = (i64, i64, (i64, i64));
        let mut memo: (Option<Cell>, [f64; 4]) = (None, [0.0; 4]);
        for j in 0..n {
            let ty = ty0 + j as i64;
            let (tile_y, local_y) = self.tile_of(ty);
            for i in 0..n {
                let tx = tx0 + i as i64;
                let (tile_x, local_x) = self.tile_of(tx);
                let tile_hash = hash3(seed, 1, tile_x, tile_y);
                let (base, mx, my, key) = if self.vinyl() {
                    // One print: lattice in tile coordinates, keyed by the print only.
                    (146.0 + 6.0 * (unit(tile_hash, 0) - 0.5), local_x, local_y, (0, 0))
                } else {
                    (132.0 + 40.0 * (unit(tile_hash, 0) - 0.5), tx as f64 + 0.5, ty as f64 + 0.5, (tile_x, tile_y))
                };
                let (gx, gy) = (mx / lattice, my / lattice);
                let (ix, iy) = (gx.floor(), gy.floor());
                let (fx, fy) = (gx - ix, gy - iy);
                let (ix, iy) = (ix as i64, iy as i64);
                let cell = (ix, iy, key);
                if memo.0 != Some(cell) {
                    let v = |a: i64, b: i64| unit(hash3(seed, 2, a + key.0 * 1_000_003, b + key.1 * 999_983), 8) - 0.5;
                    memo = (Some(cell), [v(ix, iy), v(ix + 1, iy), v(ix, iy + 1), v(ix + 1, iy + 1)]);
                }
                let c = memo.1;
                let top = c[0] * (1.0 - fx) + c[1] * fx;
                let bottom = c[2] * (1.0 - fx) + c[3] * fx;
                let mottle = top * (1.0 - fy) + bottom * fy;
                albedo[j * n + i] = (base + 24.0 * mottle) as f32;
            }
        }
    }

    /// Layer 2: chips, rasterised disc by disc into the chunk and clipped to their tile.
    fn paint_chips(&self, albedo: &mut [f32], tx0: i64, ty0: i64) {
        let n = CHUNK_TEXELS;
        let tile = self.tile_size_texels();
        let cell = CHIP_CELL_M / TEXEL_M;
        let max_r = 1.8e-3 / TEXEL_M;
        let cells_per_tile = (tile / cell).ceil() as i64;
        // Tiles overlapping the chunk.
        let tile_lo_x = ((tx0 as f64) / tile).floor() as i64;
        let tile_hi_x = (((tx0 + n) as f64) / tile).floor() as i64;
        let tile_lo_y = ((ty0 as f64) / tile).floor() as i64;
        let tile_hi_y = (((ty0 + n) as f64) / tile).floor() as i64;
        for tile_y in tile_lo_y..=tile_hi_y {
            for tile_x in tile_lo_x..=tile_hi_x {
                let (ox, oy) = (tile_x as f64 * tile, tile_y as f64 * tile);
                // Cells of this tile overlapping the chunk (with the largest chip's margin).
                let c_lo_x = (((tx0 as f64 - max_r - ox) / cell).floor() as i64).max(0);
                let c_hi_x = (((tx0 + n) as f64 + max_r - ox) / cell).floor() as i64;
                let c_lo_y = (((ty0 as f64 - max_r - oy) / cell).floor() as i64).max(0);
                let c_hi_y = (((ty0 + n) as f64 + max_r - oy) / cell).floor() as i64;
                for ci in c_lo_y..=c_hi_y.min(cells_per_tile - 1) {
                    for cj in c_lo_x..=c_hi_x.min(cells_per_tile - 1) {
                        let (ka, kb) = if self.vinyl() { (cj, ci) } else { (cj + tile_x * 4096, ci + tile_y * 4096) };
                        let h = hash3(self.cfg.seed, 3, ka, kb);
                        let count = 1 + (h % 3) as u32;
                        for k in 0..count {
                            let hk = hash3(self.cfg.seed, 4 + u64::from(k), ka, kb);
                            let centre_x = ox + (cj as f64 + unit(hk, 0)) * cell;
                            let centre_y = oy + (ci as f64 + unit(hk, 24)) * cell;
                            let r = (0.4e-3 + 1.4e-3 * unit(hk, 40).powi(2)) / TEXEL_M;
                            let tone = unit(hash3(self.cfg.seed, 9, ka, kb + i64::from(k) * 7919), 0);
                            let value = if tone < 0.45 {
                                35.0 + 40.0 * tone
                            } else if tone < 0.8 {
                                200.0 + 150.0 * (tone - 0.45)
                            } else {
                                100.0 + 100.0 * (tone - 0.8)
                            };
                            let clip = (ox, oy, ox + tile, oy + tile);
                            disc(albedo, tx0, ty0, (centre_x, centre_y), r, value as f32, clip);
                        }
                    }
                }
            }
        }
    }

    /// Layers 3 and 4: per-texel grain, then grout lines over the tile edges.
    fn paint_grain_and_grout(&self, albedo: &mut [f32], tx0: i64, ty0: i64) {
        let n = CHUNK_TEXELS as usize;
        let seed = self.cfg.seed;
        let half_grout = 0.5 * self.cfg.grout_width_m / TEXEL_M;
        let tile = self.tile_size_texels();
        for j in 0..n {
            let ty = ty0 + j as i64;
            let (_, local_y) = self.tile_of(ty);
            let grout_y = local_y < half_grout || local_y > tile - half_grout;
            for i in 0..n {
                let tx = tx0 + i as i64;
                let (_, local_x) = self.tile_of(tx);
                let world = unit(hash3(seed, 20, tx, ty), 0) - 0.5;
                let a = &mut albedo[j * n + i];
                if grout_y || local_x < half_grout || local_x > tile - half_grout {
                    *a = 70.0 + 30.0 * world as f32;
                } else if self.vinyl() {
                    let print = unit(hash3(seed, 21, local_x as i64, local_y as i64), 0) - 0.5;
                    *a += (18.0 * print + 10.0 * world) as f32;
                } else {
                    *a += (24.0 * world) as f32;
                }
            }
        }
    }
}

/// Paints a disc (centre and radius in global texels) into a chunk at (tx0, ty0), clipped to the
/// rectangle `clip` (global texels: x0, y0, x1, y1).
fn disc(albedo: &mut [f32], tx0: i64, ty0: i64, centre: (f64, f64), r: f64, value: f32, clip: (f64, f64, f64, f64)) {
    let n = CHUNK_TEXELS;
    let x_lo = ((centre.0 - r).max(clip.0).floor() as i64).max(tx0);
    let x_hi = ((centre.0 + r).min(clip.2 - 1.0).ceil() as i64).min(tx0 + n - 1);
    let y_lo = ((centre.1 - r).max(clip.1).floor() as i64).max(ty0);
    let y_hi = ((centre.1 + r).min(clip.3 - 1.0).ceil() as i64).min(ty0 + n - 1);
    let r2 = r * r;
    for ty in y_lo..=y_hi {
        let dy = ty as f64 + 0.5 - centre.1;
        for tx in x_lo..=x_hi {
            let dx = tx as f64 + 0.5 - centre.0;
            if dx * dx + dy * dy <= r2 {
                albedo[((ty - ty0) * n + (tx - tx0)) as usize] = value;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_same_seed_paints_the_same_floor_after_eviction() {
        let cfg = FloorTextureConfig { max_cached_chunks: 32, ..FloorTextureConfig::default() };
        let mut tex = FloorTexture::new(cfg);
        let first: Vec<u8> = (0..200).map(|i| tex.albedo_at(0.0123 + i as f64 * 0.0007, -0.031)).collect();
        // Walk 40 m away: the cache stays bounded and the first chunks are dropped.
        for k in 0..400 {
            tex.albedo_at(k as f64 * 0.1, 3.0);
        }
        assert!(tex.cached_chunks() <= 32, "{} chunks cached", tex.cached_chunks());
        let again: Vec<u8> = (0..200).map(|i| tex.albedo_at(0.0123 + i as f64 * 0.0007, -0.031)).collect();
        assert_eq!(first, again);
    }

    #[test]
    fn vinyl_tiles_repeat_one_print_and_terrazzo_tiles_do_not() {
        for (style, repeats) in [(FloorStyle::VinylPrint, true), (FloorStyle::Terrazzo, false)] {
            let mut tex = FloorTexture::new(FloorTextureConfig { style, ..FloorTextureConfig::default() });
            let (mut same, total) = (0, 400);
            for i in 0..total {
                let (x, y) = (0.02 + (i % 20) as f64 * 0.011, 0.03 + (i / 20) as f64 * 0.012);
                // Same place in the next tile along x, texel-aligned (0.3 m = 600 texels).
                if tex.albedo_at(x, y).abs_diff(tex.albedo_at(x + 0.3, y)) <= 16 {
                    same += 1;
                }
            }
            // Vinyl differs only by the wear-layer grain and the batch shift (within 16 DN).
            if repeats {
                assert!(same > total * 9 / 10, "{style:?}: only {same}/{total} texels repeat");
            } else {
                assert!(same < total * 6 / 10, "{style:?}: {same}/{total} texels repeat");
            }
        }
    }

    #[test]
    fn grout_lines_are_darker_than_tiles() {
        let mut tex = FloorTexture::new(FloorTextureConfig::default());
        let grout: f64 = (0..100).map(|i| f64::from(tex.albedo_at(0.3, 0.05 + i as f64 * 0.002))).sum::<f64>() / 100.0;
        let tile: f64 = (0..100).map(|i| f64::from(tex.albedo_at(0.15, 0.05 + i as f64 * 0.002))).sum::<f64>() / 100.0;
        assert!(grout + 40.0 < tile, "grout {grout:.0} vs tile {tile:.0}");
    }

    fn std_over_tiles(tex: &mut FloorTexture, tiles: i64) -> Vec<f64> {
        (0..tiles)
            .map(|t| {
                let v: Vec<f64> =
                    (0..400)
                        .map(|i| {
                            f64::from(tex.albedo_at(
                                t as f64 * 0.3 + 0.01 + (i % 20) as f64 * 0.014,
                                0.01 + (i / 20) as f64 * 0.014,
                            ))
                        })
                        .collect();
                let m = v.iter().sum::<f64>() / v.len() as f64;
                (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / v.len() as f64).sqrt()
            })
            .collect()
    }

    #[test]
    fn texture_poor_tiles_keep_only_their_contrast_and_the_fraction_picks_them() {
        let normal = std_over_tiles(&mut FloorTexture::new(FloorTextureConfig::default()), 40);
        let cfg =
            FloorTextureConfig { plain_tile_fraction: 0.5, plain_tile_contrast: 0.05, ..FloorTextureConfig::default() };
        let poor = std_over_tiles(&mut FloorTexture::new(cfg), 40);
        let mut flat = 0;
        for (n, p) in normal.iter().zip(&poor) {
            if p < n {
                // Rounding to u8 adds up to 0.29 DN of std; the layers' contrast drops 20-fold.
                assert!(*p < 0.05 * n + 0.6, "a poor tile: std {p:.2} DN vs {n:.2} normal");
                flat += 1;
            } else {
                assert_eq!(p, n, "an untouched tile changed");
            }
        }
        assert!((10..=30).contains(&flat), "{flat} of 40 tiles texture-poor at fraction 0.5");
        let none = FloorTextureConfig { plain_tile_fraction: 0.0, ..FloorTextureConfig::default() };
        assert_eq!(std_over_tiles(&mut FloorTexture::new(none), 40), normal);
    }
}
