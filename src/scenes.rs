//! The built-in scenes (the files in `scenes/`, embedded in the binary).

/// (name, file text) of every built-in scene; the first is the default of `grsph run`.
pub const BUILTIN: &[(&str, &str)] = &[
    (
        "marti_mueller_1",
        include_str!("../scenes/marti_mueller_1.toml"),
    ),
    (
        "marti_mueller_2",
        include_str!("../scenes/marti_mueller_2.toml"),
    ),
    ("wall_shock", include_str!("../scenes/wall_shock.toml")),
    (
        "circular_orbit_schwarzschild",
        include_str!("../scenes/circular_orbit_schwarzschild.toml"),
    ),
    (
        "eccentric_orbit_schwarzschild",
        include_str!("../scenes/eccentric_orbit_schwarzschild.toml"),
    ),
    (
        "circular_orbit_kerr",
        include_str!("../scenes/circular_orbit_kerr.toml"),
    ),
    (
        "eccentric_orbit_kerr",
        include_str!("../scenes/eccentric_orbit_kerr.toml"),
    ),
    ("star", include_str!("../scenes/star.toml")),
    ("tde", include_str!("../scenes/tde.toml")),
];

/// The text of a built-in scene.
pub fn builtin(name: &str) -> Option<&'static str> {
    BUILTIN.iter().find(|(n, _)| *n == name).map(|(_, t)| *t)
}
