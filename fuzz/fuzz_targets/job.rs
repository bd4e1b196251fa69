//! The job-file parser and its validation on arbitrary bytes. Any panic is a bug; errors are
//! fine.
#![no_main]

use libfuzzer_sys::fuzz_target;
use panelize::input::text;
use panelize::job::Job;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = text::decode(data.to_vec()) {
        let _ = Job::parse(&text, Path::new("fuzz.toml"), Path::new("."));
    }
});
