// SPDX-License-Identifier: MIT
// Read a TM-25 ray file with the tm25ray crate; print its header as JSON on stdout and write the decoded rays
// (x y z kx ky kz flux, little-endian f32) to the output file, for the test to compare with filtercam's far field.
use std::io::Write;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.len() != 3 {
        eprintln!("usage: tm25-reader FILE.TM25RAY RAYS.f32");
        std::process::exit(2);
    }
    let bytes = std::fs::read(&args[1]).unwrap_or_else(|e| {
        eprintln!("{}: {}", args[1], e);
        std::process::exit(1)
    });
    let file = tm25ray::Tm25File::parse(&bytes).unwrap_or_else(|e| {
        eprintln!("{}: {}", args[1], e);
        std::process::exit(1)
    });
    let h = &file.header;
    let mut out = Vec::with_capacity(file.rays.len() * 28);
    let mut flux_sum = 0.0f64;
    for ray in file.rays.iter() {
        let flux = ray.radiant_flux_w.or(ray.luminous_flux_lm).unwrap_or(f32::NAN);
        flux_sum += flux as f64;
        for v in [ray.x, ray.y, ray.z, ray.kx, ray.ky, ray.kz, flux] {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }
    std::fs::File::create(&args[2]).and_then(|mut f| f.write_all(&out)).unwrap_or_else(|e| {
        eprintln!("{}: {}", args[2], e);
        std::process::exit(1)
    });
    let f = &h.flags;
    println!(
        "{{\"version\": {}, \"n_rays\": {}, \"radiant_flux_w\": {}, \"luminous_flux_lm\": {}, \"spectral_id\": {}, \
         \"flags\": [{}, {}, {}, {}, {}, {}, {}, {}], \"record_size\": {}, \"ray_start\": {}, \"ray_flux_sum\": {:e}, \
         \"creation_method\": {}}}",
        h.version, h.n_rays, h.radiant_flux_w, h.luminous_flux_lm, h.spectral_id.to_i32(), f.position as i32,
        f.direction as i32, f.radiant_flux as i32, f.wavelength as i32, f.luminous_flux as i32, f.stokes as i32,
        f.tristimulus as i32, f.spectrum_index as i32, h.record_size(), h.ray_start, flux_sum, h.creation_method
    );
}
