//! NetPocket plant (being built).
