"""Built-in TOML tracks shipped with hybridlap (one ``<name>.toml`` per track)."""
