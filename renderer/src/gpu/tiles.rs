//! Several images rendered as tiles of one large target: one render pass
//! and one read-back per batch, which lets a software rasterizer spread
//! the work over all cores.

/// A grid of `cols` x `rows` tiles of `width` x `height` pixels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TileLayout {
    pub width: u32,
    pub height: u32,
    pub cols: u32,
    pub rows: u32,
}

impl TileLayout {
    /// The largest grid of at most `max_tiles` tiles that fits in a
    /// `max_dim`-pixel texture, preferring square-ish atlases.
    pub fn new(width: u32, height: u32, max_tiles: u32, max_dim: u32) -> TileLayout {
        let max_cols = (max_dim / width).max(1);
        let max_rows = (max_dim / height).max(1);
        let mut best = TileLayout { width, height, cols: 1, rows: 1 };
        for cols in 1..=max_cols.min(max_tiles) {
            let rows = (max_tiles / cols).min(max_rows).max(1);
            let n = cols * rows;
            let better = n > best.capacity()
                || (n == best.capacity() && cols.abs_diff(rows) < best.cols.abs_diff(best.rows));
            if better {
                best = TileLayout { width, height, cols, rows };
            }
        }
        best
    }

    /// Tiles in the grid.
    pub fn capacity(&self) -> u32 {
        self.cols * self.rows
    }

    /// Atlas size in pixels.
    pub fn atlas_size(&self) -> (u32, u32) {
        (self.width * self.cols, self.height * self.rows)
    }

    /// Pixel origin (x, y) of tile `i`.
    pub fn origin(&self, i: u32) -> (u32, u32) {
        ((i % self.cols) * self.width, (i / self.cols) * self.height)
    }

    /// Atlas rows holding the first `n` tiles.
    pub fn rows_used(&self, n: u32) -> u32 {
        n.div_ceil(self.cols).min(self.rows) * self.height
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layouts_fit_and_cover() {
        let t = TileLayout::new(640, 480, 16, 8192);
        assert_eq!(t.capacity(), 16);
        assert_eq!(t.atlas_size(), (2560, 1920));
        assert_eq!(t.origin(5), (640, 480));
        assert_eq!(t.rows_used(5), 960);
        let big = TileLayout::new(5000, 5000, 16, 8192);
        assert_eq!(big.capacity(), 1);
    }
}
