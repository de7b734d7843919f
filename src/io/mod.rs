//! Files in and out: SI params files (TOML), the JSON of `solve`, the CSV files, atomic
//! writes.

pub mod atomic;
pub mod csv;
pub mod json;
pub mod params;

pub use atomic::{
    MAX_INPUT_BYTES, read_small_text, remove_temporaries, write_atomic, write_atomic_with,
    write_set,
};
pub use csv::{
    BOUNDARY_HEADER, BOUNDARY_SECONDS_HEADER, GRID_HEADER, GRID_SECONDS_HEADER, OPTIMAL_HEADER,
    OPTIMAL_SECONDS_HEADER, TRAJECTORY_HEADER, TRAJECTORY_SI_HEADER, boundary_csv, grid_csv, num,
    trajectory_csv, write_grid_csv,
};
pub use json::answer_json;
pub use params::{PARAM_KEYS, ParamsError, parse_params, read_params};
