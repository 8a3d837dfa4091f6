//! How many renderers to draw with at once: on a software adapter (lavapipe) one per
//! core, at most two. lavapipe's work before and after rasterizing a pass (command
//! processing, vertex work, fences) runs on one thread, so a second device renders while
//! the first is in it; two were measured on the 2-core machine (README, performance).
//! On a GPU one renderer keeps it busy.

use super::{DepthRenderer, RenderError};

/// Most renderers [`renderers_for`] opens.
pub const MAX_SOFTWARE_RENDERERS: usize = 2;

/// `first` and, on a software adapter with more than one core, further renderers on the
/// same adapter (each its own device), up to one per core and [`MAX_SOFTWARE_RENDERERS`].
pub fn renderers_for(first: DepthRenderer) -> Result<Vec<DepthRenderer>, RenderError> {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let count =
        if first.context().is_software() { cores.clamp(1, MAX_SOFTWARE_RENDERERS) } else { 1 };
    let mut renderers = vec![first];
    while renderers.len() < count {
        renderers.push(DepthRenderer::new()?);
    }
    Ok(renderers)
}
