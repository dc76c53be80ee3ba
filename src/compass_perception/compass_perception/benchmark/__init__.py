"""CompassAD-style procedural benchmark: objects, compositions, queries, rendering and storage."""
