"""The Optimal Control Model (Kleinman, Baron & Levison): solver (`solver`), time-domain block
(`block`), TOML reading (`reading`)."""
