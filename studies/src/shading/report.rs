//! The shading sections of `downpour report accuracy`: the shadow map's Poisson PCF against the
//! disk it samples, the ripple normals' Sobel filter and 8-bit map against a standing wave's
//! analytic normal, and the lightmap bake's noise against its rays per texel. [`pcf_rows`],
//! [`crate::shading::kernel::device_pcf`], [`crate::shading::sobel::rows`] and
//! [`crate::shading::bake::bake_noise`] are the studies (the tests call them too);
//! [`write_sections`] runs them and appends the tables and the plots.

use std::fmt::Write as _;
use std::path::Path;

use downpour_dsl::build::load_effects;
use downpour_dsl::includes::IncludeLibrary;
use downpour_dsl::scene_parse::load_scene;
use downpour_dsl::Diagnostic;
use downpour_runtime::vulkan::Device;

use super::bake::{bake_noise, rays_traced, BakeStudy, RAYS, REFERENCE_RAYS, REPEATS};
use super::kernel::{device_pcf, GpuPcf};
use super::pcf::{self, DiskKind, PcfRow, PcfSetup, RADIUS_TEXELS, REFERENCE_TAPS};
use super::sobel::{self, SobelRow};
use crate::report::{io, repository, sci, ReportError};
use crate::water::plot::{legend, write_log_log_labelled, PlotLabels, Series};

/// The scene the bake study bakes (a box's shadow on a plane: 128² and 64² lightmaps).
pub const BAKE_SCENE: &str = "scenes/test_shadow/scene.toml";
/// Threads the bake is timed with (one: the machine is shared, and one thread times steadily).
pub const BAKE_THREADS: usize = 1;
/// The reference taps the PCF reference is checked against.
pub const REFERENCE_CHECK_TAPS: usize = 16384;

/// The library's `POISSON_DISK_8`, from `includes/math.glsl`.
pub fn library_disk(includes: &Path) -> Result<Vec<[f64; 2]>, ReportError> {
    let path = includes.join("math.glsl");
    let text = std::fs::read_to_string(&path).map_err(io(&path))?;
    pcf::library_disk(&text).ok_or_else(|| {
        ReportError::Shader(
            Diagnostic::plain(format!("{}: no `POISSON_DISK_8[8]` of 8 `vec2` taps to study", path.display())).into(),
        )
    })
}

/// The PCF study at `setup`: the library's set then the generated ones, the penumbra's pixels.
pub fn pcf_rows(includes: &Path, setup: &PcfSetup) -> Result<(Vec<PcfRow>, usize), ReportError> {
    Ok(pcf::rows(&library_disk(includes)?, setup))
}

/// The largest change of the reference's lit fraction over the penumbra from
/// `setup.reference_taps` to `taps` taps.
pub fn reference_change(setup: &PcfSetup, taps: usize) -> f64 {
    let tiles = setup.tiles(&pcf::occluders());
    let finer = pcf::reference_disk(taps);
    pcf::penumbra(setup, &tiles)
        .iter()
        .map(|px| (pcf::pcf(&tiles[px.occluder], &finer, [1.0, 0.0], px.p) - px.reference).abs())
        .fold(0.0, f64::max)
}

/// Timed rounds of the filters over the map (each filter's smallest time is reported).
pub const GPU_REPEATS: usize = 5;

/// Runs the three studies and appends their sections to `md`, the plots into `out` (the library
/// in the repository that holds `includes`; the PCF kernel on `device`).
pub fn write_sections(
    md: &mut String,
    out: &Path,
    device: &Device,
    includes: &Path,
    command: &str,
) -> Result<(), ReportError> {
    let root = repository(includes);
    let library = IncludeLibrary::load(includes, &includes.to_string_lossy()).map_err(ReportError::Shader)?;
    let setup = PcfSetup::default();
    let (rows, pixels) = pcf_rows(includes, &setup)?;
    let moved = reference_change(&setup, REFERENCE_CHECK_TAPS);
    let gpu = device_pcf(device, &library, &setup, &library_disk(includes)?, GPU_REPEATS)?;
    write_pcf_section(md, out, command, &setup, &rows, pixels, moved, (&device.info().name, &gpu))?;

    let effect_path = root.join("materials/water/water.effect.toml");
    let effect = load_effects(&[(effect_path.clone(), effect_path.display().to_string())])
        .map_err(ReportError::Shader)?
        .remove(0);
    let splat = effect.param("wavelength").and_then(|p| p.default.first().copied());
    write_sobel_section(md, out, command, &sobel::rows(), splat)?;

    let scene = load_scene(&root.join(BAKE_SCENE)).map_err(ReportError::Shader)?;
    let study = bake_noise(&scene, &RAYS, REFERENCE_RAYS, BAKE_THREADS, REPEATS).map_err(ReportError::Shader)?;
    write_bake_section(md, out, command, &study, scene.ambient)?;
    write_rgbs_filter_section(md, command);
    Ok(())
}

#[allow(clippy::too_many_arguments)]
fn write_pcf_section(
    md: &mut String,
    out: &Path,
    command: &str,
    setup: &PcfSetup,
    rows: &[PcfRow],
    pixels: usize,
    moved: f64,
    (device, gpu): (&str, &GpuPcf),
) -> Result<(), ReportError> {
    let _ = writeln!(md, "## Shadows: Poisson PCF against the disk it samples\n");
    let _ = writeln!(
        md,
        "`shadow_pcf_fixed` and `shadow_pcf_rotated` (`includes/shadow.glsl`) average 8 taps of `POISSON_DISK_8` \
         (`includes/math.glsl`, read from the file), scaled by the PCF radius of {RADIUS_TEXELS} texels of the \
         {}² 16-bit map (`frame.shadow_params.w`, set in `runtime/src/frame_data.rs`), each tap one `texture()` of \
         the `sampler2DShadow`: the hardware's 2×2 compare-bilinear (the four texels around the tap compared \
         `reference <= stored`, LESS_OR_EQUAL, mixed by the bilinear weights). The rotated kernel turns the taps by \
         a pixel's texel of the 16² rotation texture (the runtime's own `rotation_pixels`, decoded and normalised \
         as the shader does; pixel (a, b) reads texel (a mod 16, b mod 16)). Mirrored on the CPU in f64 \
         (`studies/src/shading/pcf.rs`) and held against the library's own functions on the device (below); \
         the cost is counted, in `texture()` calls and texels read a pixel, and timed on the device. The reference is the same compare-bilinear averaged over the whole disk of the same radius, \
         {REFERENCE_TAPS} taps at the midpoints of equal-area polar strata (it moves by at most {} at any pixel \
         when refined to {REFERENCE_CHECK_TAPS}). The depth map: an occluder at depth 0.3 over a flat receiver at \
         0.7 facing the light, the reference depth the receiver's less the constant bias, so the occluder's shape \
         alone decides every compare; three shapes off the texel grid: a straight edge at 20° to the columns, a \
         right-angled corner, a disc of 3 texels' radius. The pixels: a grid {} texels apart over ±{} texels \
         around each shape, kept where the reference is strictly between 0 and 1 (the penumbra, {pixels} pixels; \
         elsewhere every kernel is exact). The error of a pixel is |lit − reference|; the rotated kernel's is split \
         over the texture's 256 angles into the RMS over pixels of the angles' mean error (*bias*: what rotation \
         does not remove) and of their standard deviation (*noise*: what it turns the pattern into). Beside the \
         library's set, sets of 4 to 64 taps by best-candidate dart throwing (fixed seed, the rim counted as a \
         neighbour), centred and stretched to the disk's second moments. ⟨r²⟩ is a set's mean squared radius (the \
         disk's is ½: more widens the penumbra), *anisotropy* the larger of its principal second moments over the \
         smaller (the disk's is 1: more, and a rotated kernel's penumbra changes width with the angle). \
         Reproduce: `{command}`.\n",
        downpour_runtime::frame_data::SHADOW_MAP_SIZE,
        sci(moved),
        setup.spacing,
        setup.half_width,
    );
    let _ = writeln!(
        md,
        "| taps | set | ⟨r²⟩ | anisotropy | min distance / radius | `texture()` a pixel (fixed / rotated) | texels read (fixed / \
         rotated) | fixed: mean \\|Δ\\| | fixed: max \\|Δ\\| | rotated: mean \\|Δ\\| | rotated: max \\|Δ\\| | rotated: RMS \
         bias | rotated: RMS noise |"
    );
    let _ = writeln!(md, "|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    for r in rows {
        let n = r.disk.len();
        let e = &r.error;
        let (b, set) = match r.kind {
            DiskKind::Library => ("**", "**`POISSON_DISK_8` (the library)**"),
            DiskKind::LibraryScaled => ("", "`POISSON_DISK_8` scaled to ⟨r²⟩ = ½"),
            DiskKind::BestCandidate => ("", "best-candidate"),
        };
        let _ = writeln!(
            md,
            "| {b}{n}{b} | {set} | {:.3} | {:.2} | {:.2} | {n} / {} | {} / {} | {b}{}{b} | {} | {b}{}{b} | {} | {} | {} |",
            pcf::second_moment(&r.disk),
            pcf::anisotropy(&r.disk),
            pcf::min_distance(&r.disk),
            n + 1,
            4 * n,
            4 * n + 1,
            sci(e.fixed_mean),
            sci(e.fixed_max),
            sci(e.rotated_mean),
            sci(e.rotated_max),
            sci(e.rotated_bias),
            sci(e.rotated_noise),
        );
    }
    write_device_pcf(md, device, gpu);
    let generated: Vec<&PcfRow> = rows.iter().filter(|r| r.kind == DiskKind::BestCandidate).collect();
    let points = |of: fn(&PcfRow) -> f64| -> Vec<(f64, f64)> {
        generated.iter().map(|r| (r.disk.len() as f64, of(r))).collect()
    };
    let fixed_slope = pcf::log_slope(&points(|r| r.error.fixed_mean));
    let noise_slope = pcf::log_slope(&points(|r| r.error.rotated_noise));
    let bias_slope = pcf::log_slope(&points(|r| r.error.rotated_bias));
    let library = rows.iter().find(|r| r.kind == DiskKind::Library);
    let scaled = rows.iter().find(|r| r.kind == DiskKind::LibraryScaled);
    let single = |of: fn(&PcfRow) -> f64| library.map(|r| vec![(r.disk.len() as f64, of(r))]).unwrap_or_default();
    let series = vec![
        Series { name: "fixed, best-candidate".into(), points: points(|r| r.error.fixed_mean) },
        Series { name: "rotated, best-candidate".into(), points: points(|r| r.error.rotated_mean) },
        Series { name: "rotated noise (RMS), best-candidate".into(), points: points(|r| r.error.rotated_noise) },
        Series { name: "the library's 8 taps, fixed".into(), points: single(|r| r.error.fixed_mean) },
        Series { name: "the library's 8 taps, rotated".into(), points: single(|r| r.error.rotated_mean) },
        Series {
            name: "the library's 8 taps scaled to ⟨r²⟩ = ½, fixed".into(),
            points: scaled.map(|r| vec![(r.disk.len() as f64, r.error.fixed_mean)]).unwrap_or_default(),
        },
    ];
    let path = out.join("accuracy-shading-pcf.png");
    let labels = PlotLabels {
        title: "Poisson PCF against the disk it samples",
        x: "taps a pixel",
        y: "mean |Δ| over the penumbra",
    };
    let (xd, yd) = write_log_log_labelled(&path, &series, &labels).map_err(io(&path))?;
    let _ = writeln!(md, "\n![PCF error against taps](accuracy-shading-pcf.png)\n");
    let _ = writeln!(
        md,
        "*The mean |Δ| over the penumbra against the taps a pixel, log-log: x from 1e{} to 1e{} taps, y from 1e{} to \
         1e{}, a grey line per decade. Series: {}. Reproduce: `{command}`.*\n",
        xd.0,
        xd.1,
        yd.0,
        yd.1,
        legend(&series)
    );
    let mut reading = String::from("Reading it: ");
    if let Some(l) = library {
        let same = generated.iter().find(|r| r.disk.len() == l.disk.len());
        let _ = write!(
            reading,
            "the library's 8 taps are off by {} on average over the penumbra and {} at worst, fixed, and {} / {} \
             rotated{}. ",
            sci(l.error.fixed_mean),
            sci(l.error.fixed_max),
            sci(l.error.rotated_mean),
            sci(l.error.rotated_max),
            same.map_or(String::new(), |g| format!(
                " (the generated 8-tap set: {} / {} fixed, with ⟨r²⟩ {:.3} against the library's {:.3})",
                sci(g.error.fixed_mean),
                sci(g.error.fixed_max),
                pcf::second_moment(&g.disk),
                pcf::second_moment(&l.disk)
            ))
        );
        let _ = write!(
            reading,
            "Rotation does not make the 8 taps more accurate on average: it trades the fixed pattern's error, the same \
             at every pixel along an edge, for noise (RMS {}) around a bias that remains (RMS {}), the radial part of \
             the error: turning the kernel averages it over angles but keeps its taps' radii, and the library's \
             ⟨r²⟩ of {:.3} against the disk's 0.5 makes its penumbra wider than the reference's. ",
            sci(l.error.rotated_noise),
            sci(l.error.rotated_bias),
            pcf::second_moment(&l.disk),
        );
        if let Some(s) = scaled {
            let _ = write!(
                reading,
                "The same taps scaled by {:.3} towards the centre (to ⟨r²⟩ = ½, at no cost) are off by {} fixed and \
                 {} rotated on average, the rotated bias down to {}; the rotated noise, {}, is what their anisotropy \
                 of {:.2} leaves (the generated 8 taps, at 1, have {}). ",
                s.disk[0][0] / l.disk[0][0],
                sci(s.error.fixed_mean),
                sci(s.error.rotated_mean),
                sci(s.error.rotated_bias),
                sci(s.error.rotated_noise),
                pcf::anisotropy(&s.disk),
                generated
                    .iter()
                    .find(|g| g.disk.len() == s.disk.len())
                    .map_or("–".to_owned(), |g| sci(g.error.rotated_noise)),
            );
        }
    }
    let _ = write!(
        reading,
        "Against taps, the generated sets' fixed mean error falls as taps^{fixed_slope:.2} (least squares, 4 to 64), \
         the rotated noise as taps^{noise_slope:.2} and the bias as taps^{bias_slope:.2}: past 16 taps what \
         remains is the pattern's angular unevenness, not the taps' radii. A tap is one `texture()` (four texels \
         compared and filtered by the hardware), the rotated kernel one fetch more. "
    );
    let _ = writeln!(
        md,
        "{reading}Not shown: the generated sets' GPU time (only the library's 8 taps run on the device; \
         another set's cost is its taps), the device's sub-texel precision of the bilinear weights in the error \
         columns (the mirror is exact; the device differs from it by the figures above), sloped receivers and \
         their acne and bias, the map's border, and how visible the error is: a fixed kernel's error is a \
         pattern repeated along every edge, the rotated kernel's a per-pixel noise, which the table scores \
         alike.\n"
    );
    Ok(())
}

fn write_device_pcf(md: &mut String, device: &str, gpu: &GpuPcf) {
    let n = downpour_runtime::frame_data::SHADOW_MAP_SIZE;
    let _ = writeln!(
        md,
        "\nOn the device (**{device}**): `shadow_hard`, `shadow_pcf_fixed` and `shadow_pcf_rotated` themselves, in a \
         compute kernel (`studies/src/shading/kernel.rs`: shadow.glsl included with `DOMAIN_SURFACE` defined and a \
         `frame` block of the two members it reads, `shadow_view_proj` the identity), on a {n}² D16 map of each \
         shape through the runtime's shadow sampler and rotation texture, at the same {} penumbra pixels: they \
         differ from the f64 mirror by at most {} (fixed), {} (rotated) and {} (hard, one tap), the device's \
         f32 and its sub-texel precision of the bilinear weights (Vulkan asks for 4 bits, most GPUs have 8, which \
         would allow differences up to about 1/512 a tap), which the mirror does not model. Cost: every texel of \
         the {n}² map (the straight edge's) filtered, 16 a row an invocation, writing nothing, timestamps around \
         the dispatch, the filters in turn, each one's smallest of {GPU_REPEATS} rounds:\n",
        gpu.pixels,
        sci(gpu.max_fixed),
        sci(gpu.max_rotated),
        sci(gpu.max_hard),
    );
    let _ = writeln!(md, "| filter | `texture()` a pixel | GPU ms over {n}² | ns a pixel |");
    let _ = writeln!(md, "|---|---:|---:|---:|");
    for (name, ms) in &gpu.ms {
        let taps = match *name {
            "hard" => "1",
            "pcf_fixed" => "8",
            _ => "8 + 1 rotation",
        };
        let (ms, ns) = match ms {
            Some(ms) => (format!("{ms:.2}"), format!("{:.1}", ms * 1e6 / f64::from(n * n))),
            None => ("–".to_owned(), "–".to_owned()),
        };
        let _ = writeln!(md, "| `shadow_{name}` | {taps} | {ms} | {ns} |");
    }
    let time = |name: &str| gpu.ms.iter().find(|(n, _)| *n == name).and_then(|(_, ms)| *ms);
    if let (Some(hard), Some(fixed), Some(rotated)) = (time("hard"), time("pcf_fixed"), time("pcf_rotated")) {
        let _ = writeln!(
            md,
            "\nOne tap takes {hard:.1} ms over the map here, the 8 fixed taps {fixed:.1} ms and the rotated kernel \
             {rotated:.1} ms: {}",
            if fixed < 2.0 * hard {
                "the time a pixel barely follows the taps on this device, whose fixed cost a pixel (the coordinates, \
                 the loop, the dispatch) is most of it, so the taps' price on a GPU is not read off these lines."
            } else {
                "the taps are the cost."
            }
        );
    }
    let _ = writeln!(md);
}

fn write_sobel_section(
    md: &mut String,
    out: &Path,
    command: &str,
    rows: &[SobelRow],
    splat: Option<f64>,
) -> Result<(), ReportError> {
    let _ = writeln!(md, "## Ripple normals: Sobel against the analytic gradient\n");
    let _ = writeln!(
        md,
        "`materials/water/water_normals.toml` turns the ripple lattice into the puddles' normal map: the 3×3 \
         heights around a cell (8 of the 9 fetches enter the slope), Sobel's `gx = ((h₂ + 2h₅ + h₈) − (h₀ + 2h₃ + \
         h₆)) / 8` and `gy` alike, the normal `normalize(−slope, 1)`, stored in RGBA8 as `n · 0.5 + 0.5` and decoded \
         by the puddles as `texel · 2 − 1`, normalised. Mirrored on the CPU in f64 (`studies/src/shading/sobel.rs`) \
         against the analytic normal of a standing wave `z = (S/k) sin(kx + 0.3) sin(ky + 0.7)`, k = 2π/λ, λ in \
         cells, its largest slope S = {} after `normal_scale` (a {:.1}° tilt), over a {}² block of interior cells. \
         In closed form the filter's slope is the analytic one times `sin k / k · (1 + cos k) / 2`: the central \
         difference's factor and Sobel's cross-smoothing, a relative error of 5k²/12 + O(k⁴), k²/6 of it the \
         central difference's; the *central* columns are the plain `(h₅ − h₃) / 2` (4 fetches) for comparison. \
         *8-bit floor*: the analytic normal through the map alone (at most asin(√3/255) = {:.3}°); *stored*: \
         Sobel's normal through the map, what the puddles read. Memory: the normal map's RGBA8 bytes for a \
         wavelength² of surface (the lattice's RG32F adds twice as much). Reproduce: `{command}`.\n",
        sobel::MAX_SLOPE,
        sobel::MAX_SLOPE.atan().to_degrees(),
        sobel::WINDOW,
        sobel::quantisation_bound_degrees(),
    );
    let _ = writeln!(
        md,
        "| cells / wavelength | slope factor: Sobel | central | Sobel: mean° | Sobel: max° | central: mean° | \
         central: max° | 8-bit floor: mean° | 8-bit floor: max° | stored: mean° | stored: max° | map bytes / λ² |"
    );
    let _ = writeln!(md, "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    for r in rows {
        let (central, sobel_factor) = sobel::slope_factors(std::f64::consts::TAU / r.wavelength);
        let _ = writeln!(
            md,
            "| {} | {:.4} | {:.4} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {} |",
            r.wavelength,
            sobel_factor,
            central,
            r.sobel_mean,
            r.sobel_max,
            r.central_mean,
            r.central_max,
            r.quantised_mean,
            r.quantised_max,
            r.stored_mean,
            r.stored_max,
            sobel::NORMAL_BYTES * (r.wavelength * r.wavelength) as u64,
        );
    }
    let order = |of: fn(&SobelRow) -> f64| {
        -pcf::log_slope(&rows.iter().filter(|r| r.wavelength >= 8.0).map(|r| (r.wavelength, of(r))).collect::<Vec<_>>())
    };
    let (sobel_order, central_order) = (order(|r| r.sobel_max), order(|r| r.central_max));
    let series = vec![
        Series { name: "Sobel, max".into(), points: rows.iter().map(|r| (r.wavelength, r.sobel_max)).collect() },
        Series {
            name: "central difference, max".into(),
            points: rows.iter().map(|r| (r.wavelength, r.central_max)).collect(),
        },
        Series {
            name: "8-bit floor, max".into(),
            points: rows.iter().map(|r| (r.wavelength, r.quantised_max)).collect(),
        },
        Series {
            name: "stored (Sobel + 8 bits), max".into(),
            points: rows.iter().map(|r| (r.wavelength, r.stored_max)).collect(),
        },
    ];
    let path = out.join("accuracy-shading-sobel.png");
    let labels = PlotLabels {
        title: "Ripple normals against a standing wave's",
        x: "cells a wavelength",
        y: "largest normal error (degrees)",
    };
    let (xd, yd) = write_log_log_labelled(&path, &series, &labels).map_err(io(&path))?;
    let _ = writeln!(md, "\n![Sobel normal error against cells per wavelength](accuracy-shading-sobel.png)\n");
    let _ = writeln!(
        md,
        "*The largest angle between the filter's normal and the analytic one against the cells per wavelength, \
         log-log: x from 1e{} to 1e{} cells, y from 1e{} to 1e{} degrees, a grey line per decade. Series: {}. \
         Reproduce: `{command}`.*\n",
        xd.0,
        xd.1,
        yd.0,
        yd.1,
        legend(&series)
    );
    let floor = rows.iter().map(|r| r.quantised_max).fold(0.0, f64::max);
    let crossing = rows.iter().find(|r| r.sobel_max < floor).map(|r| r.wavelength);
    let mut reading = format!(
        "Reading it: the largest angle falls as λ^−{sobel_order:.2} for Sobel and λ^−{central_order:.2} for the \
         central difference (least squares over 8 to 64 cells a wavelength): both second order, Sobel's error \
         about 2.5× the central difference's at every resolution (5k²/12 against k²/6), the price of its \
         smoothing across the derivative, which the table does not reward (it makes the normals less noisy on a \
         noisy lattice; this wave has no noise). The 8-bit map's floor is {floor:.3}° at most, whatever the \
         wavelength{}. ",
        crossing.map_or(String::new(), |w| format!(
            "; Sobel's error falls below it from {w} cells a wavelength on, where storing the normals in 16 bits \
             would start to pay"
        ))
    );
    if let (Some(w), Some(r)) = (splat, rows.iter().find(|r| Some(r.wavelength) == splat)) {
        let (_, f) = sobel::slope_factors(std::f64::consts::TAU / w);
        let _ = write!(
            reading,
            "The water effect's raindrop splat has a wavelength of {w} cells by default (`wavelength` of \
             `materials/water/water.effect.toml`): there the Sobel slope is {:.0}% of the true one and the normal \
             off by up to {:.1}° at this wave's tilt; the ripples the lattice carries at 4 cells a wavelength are \
             drawn much flatter than they are. ",
            100.0 * f,
            r.sobel_max
        );
    }
    let _ = writeln!(
        md,
        "{reading}Not shown: the lattice's boundary (every cell here is interior, its heights the analytic wave's), \
         the lattice's own dispersion (a simulated wave at 4 cells a wavelength is not this wave), the f32 arithmetic, \
         the puddles' bilinear filtering of the map between texels, and the cost, which is fixed: 9 fetches and a \
         normalize a texel, whatever the resolution; a finer lattice costs its cells², in memory and time.\n"
    );
    Ok(())
}

fn write_bake_section(
    md: &mut String,
    out: &Path,
    command: &str,
    study: &BakeStudy,
    ambient: [f32; 3],
) -> Result<(), ReportError> {
    let _ = writeln!(md, "## Lightmaps: the bake's noise against its rays\n");
    let _ = writeln!(
        md,
        "The lightmap bake (`assets/src/bake.rs`) adds to the direct light of each texel (one shadow ray a light, \
         the same at any count) the scene's ambient times the ambient occlusion, the unoccluded fraction of \
         `ao_rays` stratified cosine-weighted rays (8 strata across the radius, `ao_rays / 8` around; the count \
         is rounded up to a multiple of 8): its one random term. `{BAKE_SCENE}` (a box's shadow on a plane, {} \
         covered texels, ambient {:?}) baked by the library's `bake_objects` at each count and at {} rays (the \
         reference), every covered texel compared in linear units before the RGBS encoding: the RMS of the \
         difference over the reference's mean texel, the mean of |Δ| / reference over the lit texels, and the \
         ambient occlusion's RMS difference (Δ over the ambient). The bake seeds each texel from its object's index \
         and its own, so it is the same numbers every run; *two seeds* is the same scene with its objects listed \
         one place later (every texel's random numbers change, the geometry does not), RMS(bake − bake′)/√2, the \
         noise measured without the reference. CPU ms: `bake_objects` on {} thread{}, the median of {REPEATS} \
         bakes (the reference: {:.0} ms, once). Reproduce: `{command}`.\n",
        study.texels,
        ambient,
        study.reference_rays,
        study.threads,
        if study.threads == 1 { "" } else { "s" },
        study.reference_ms,
    );
    let _ = writeln!(
        md,
        "| `ao_rays` | rays traced a texel | RMS Δ / mean | mean \\|Δ\\| / texel | AO RMS Δ | AO RMS, two seeds | CPU ms |"
    );
    let _ = writeln!(md, "|---:|---:|---:|---:|---:|---:|---:|");
    for r in &study.rows {
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} | {:.0} |",
            r.ao_rays,
            rays_traced(r.ao_rays),
            sci(r.rms_relative),
            sci(r.mean_relative),
            sci(r.ao_rms),
            sci(r.seeds_rms),
            r.ms
        );
    }
    let _ = writeln!(
        md,
        "| {REFERENCE_RAYS} (reference) | {} | – | – | – | – | {:.0} |",
        rays_traced(REFERENCE_RAYS),
        study.reference_ms
    );
    let slope = study.slope();
    let seeds_slope = pcf::log_slope(
        &study.rows.iter().map(|r| (f64::from(rays_traced(r.ao_rays)), r.seeds_rms)).collect::<Vec<_>>(),
    );
    let series = vec![
        Series {
            name: "AO RMS against the reference".into(),
            points: study.rows.iter().map(|r| (r.ms, r.ao_rms)).collect(),
        },
        Series {
            name: "AO RMS from two seeds".into(),
            points: study.rows.iter().map(|r| (r.ms, r.seeds_rms)).collect(),
        },
    ];
    let path = out.join("accuracy-shading-bake.png");
    let labels =
        PlotLabels { title: "Lightmap bake: ambient-occlusion noise", x: "bake CPU ms (1 thread)", y: "AO RMS error" };
    let (xd, yd) = write_log_log_labelled(&path, &series, &labels).map_err(io(&path))?;
    let _ = writeln!(md, "\n![bake noise against CPU ms](accuracy-shading-bake.png)\n");
    let _ = writeln!(
        md,
        "*The ambient occlusion's RMS error against the bake's CPU ms, one point per count ({} to {} rays), log-log: \
         x from 1e{} to 1e{} ms, y from 1e{} to 1e{}, a grey line per decade. Series: {}. Reproduce: `{command}`.*\n",
        rays_traced(RAYS[0]),
        rays_traced(RAYS[RAYS.len() - 1]),
        xd.0,
        xd.1,
        yd.0,
        yd.1,
        legend(&series)
    );
    let agree = study
        .rows
        .iter()
        .map(|r| r.seeds_rms / r.ao_rms)
        .fold((f64::MAX, 0.0f64), |(lo, hi), q| (lo.min(q), hi.max(q)));
    let time_slope =
        pcf::log_slope(&study.rows.iter().map(|r| (f64::from(rays_traced(r.ao_rays)), r.ms)).collect::<Vec<_>>());
    let rate = if slope < -0.6 {
        "faster than plain Monte Carlo's 1/√N (−0.5): the rays are stratified, and a stratum that no visibility \
             edge crosses adds no variance. With 8 strata across the radius and N/8 around, the strata an edge \
             crosses grow with N only for the edges that run around the hemisphere (a horizon at one elevation), \
             not for those that run up it, so the rate lies between −1 and −0.5 and tends to −0.5 as N grows"
    } else {
        "about plain Monte Carlo's 1/√N (−0.5): the stratification buys little on this scene's edges"
    };
    let _ = writeln!(
        md,
        "Reading it: the ambient occlusion's RMS error falls as rays^{slope:.2} (least squares over the counts), \
         {rate}. The two seeds' estimate falls as rays^{seeds_slope:.2} and is {:.2} to {:.2} times the error \
         against the reference: the reference's own noise is small beside it, and what the error measures is the \
         bake's noise. The time grows as rays^{time_slope:.2} (a fixed part, the rasterising and the direct \
         light, then the rays). Relative to the texels the noise is small wherever the direct light dominates \
         (the RMS over the mean texel); in the shadow, where the ambient is all there is, it is the occlusion's \
         own (the mean relative error, which the shadowed texels dominate). Not shown: the RGBS encoding's \
         rounding after the bake (a step of 1/255 of the texel's scale), other scenes (more occluders, longer \
         occlusion rays, where more edges run around the hemisphere), the noise's look (a texel-sized grain, \
         filtered by the bilinear read), and the bake's time on other machines or thread counts.\n",
        agree.0, agree.1
    );
    Ok(())
}

fn write_rgbs_filter_section(md: &mut String, command: &str) {
    use super::rgbs_filter::{self as f, Filter};
    let _ = writeln!(md, "## Shading: filtering the RGBS lightmaps\n");
    let _ = writeln!(
        md,
        "A lamp's pool of light on a dark floor ({} · exp(−r²/σ²) + {}, σ = {} texels) baked into a {}² RGBS \
         lightmap of range {} as the baker encodes it (the smallest of the four scales that holds the value, 8-bit \
         colour), read at {} points a texel in each direction (`studies/src/shading/rgbs_filter.rs`, f64). The \
         reference is the bilinear blend of the exact texel values (a float lightmap and a linear sampler), so the \
         rows measure the filtering; the last row is the encoding's own rounding at the texel centres. Relative \
         errors |Δ| / reference. The library reads lightmaps with `rgbs_decode_bilinear` (four fetches); a \
         linear sampler on the stored texels (one fetch) blends scales with colours and decodes wrongly where \
         neighbours' scales differ; nearest sampling (one fetch, before) shows the texels as blocks. Reproduce: \
         `{command}`.\n",
        f::POOL,
        f::FLOOR,
        f::SIGMA_TEXELS,
        f::SIZE,
        f::RANGE,
        f::MAGNIFY,
    );
    let _ = writeln!(md, "| read | fetches | max \\|Δ\\| / ref | mean \\|Δ\\| / ref | points off by > 5 % |");
    let _ = writeln!(md, "|---|---:|---:|---:|---:|");
    let row = |md: &mut String, name: &str, fetches: String, e: f::FilterError| {
        let _ = writeln!(
            md,
            "| {name} | {fetches} | {} | {} | {:.2} % |",
            sci(e.max_relative),
            sci(e.mean_relative),
            100.0 * e.over_5_percent
        );
    };
    for filter in Filter::ALL {
        row(md, filter.name(), filter.fetches().to_string(), f::measure(filter));
    }
    row(md, "the encoding alone (texel centres)", "–".to_owned(), f::encoding_error());
    let _ = writeln!(
        md,
        "\nWhat it does not show: the GPU time of the four fetches (a lightmap read is one of a dozen texture reads \
         of a wet surface), mipmaps (lightmaps keep one level), and colour: one channel, where the scale is shared \
         by three.\n"
    );
}
