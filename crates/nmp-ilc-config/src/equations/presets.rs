//! The presets written in the equations format: TOML files under `crates/nmp-ilc-config/presets/`, embedded
//! in the build, each applied over the `paper` preset (`config::preset`).

/// The equations presets as TOML over the paper preset's controller, reference and simulation.
pub fn preset_text(name: &str) -> Option<&'static str> {
    Some(match name {
        "cart-pole-equations" => include_str!("../../presets/cart-pole-equations.toml"),
        "furuta" => include_str!("../../presets/furuta.toml"),
        "furuta-rig" => include_str!("../../presets/furuta-rig.toml"),
        "ip02" => include_str!("../../presets/ip02.toml"),
        "double-cart-pole" => include_str!("../../presets/double-cart-pole.toml"),
        "pvtol" => include_str!("../../presets/pvtol.toml"),
        "quadruple-tank" => include_str!("../../presets/quadruple-tank.toml"),
        _ => return None,
    })
}
