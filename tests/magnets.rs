//! The magnets a lab has (one test binary): field sources as a list and a magnet's closed form
//! in runs (`sources`), saturating particles (`saturation`), and the magnetic force checked by
//! virtual work (`virtual_work`).
//!
//! Run: `cargo test --release --test magnets`.
mod common;
#[path = "magnets/saturation.rs"]
mod saturation;
#[path = "magnets/sources.rs"]
mod sources;
#[path = "magnets/virtual_work.rs"]
mod virtual_work;
