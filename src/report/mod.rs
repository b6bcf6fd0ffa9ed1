//! Figures and the HTML report (being written).
