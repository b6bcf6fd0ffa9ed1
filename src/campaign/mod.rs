//! Campaign files (being written by the campaign work): see ARCHITECTURE.md.
