//! Command groups of the `vpg` tool, one module each.
