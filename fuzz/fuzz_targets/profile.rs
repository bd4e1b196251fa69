//! The hot-wire machine profile reader on arbitrary bytes, and every profile it accepts
//! planning and formatting a small twisted strip (placement, envelopes, kerf, leads, the
//! approach, G-code and CSV). Any panic is a bug; errors are fine.
#![no_main]

use libfuzzer_sys::fuzz_target;
use panelize::export::gcode::{mould_gcode, moulds_csv, rulings_csv};
use panelize::fabricate::hotwire::{
    HotwireSettings, MachineProfile, RuledStripInput, plan_moulds,
};
use panelize::input::text;
use panelize::math::Vec3;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = text::decode(data.to_vec()) else {
        return;
    };
    let Ok(profile) = MachineProfile::from_toml(&text, "fuzz.toml") else {
        return;
    };
    // A strip of the hypar z = x·y / 800: rulings x = const.
    let rulings = (0..=12)
        .map(|i| {
            let x = -120.0 + 20.0 * i as f64;
            [
                Vec3::new(x, -150.0, x * -150.0 / 800.0),
                Vec3::new(x, 150.0, x * 150.0 / 800.0),
            ]
        })
        .collect();
    let strips = [RuledStripInput { rulings }];
    if let Ok(plan) = plan_moulds(&strips, None, &profile, &HotwireSettings::default()) {
        for m in &plan.moulds {
            let _ = mould_gcode(m, &profile);
        }
        let _ = rulings_csv(&plan);
        let _ = moulds_csv(&plan);
    }
});
