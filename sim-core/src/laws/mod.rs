//! Pair interaction laws (being written). See the module docs once filled in.
