//! The post sections of `downpour report accuracy`: the Kawase glow against the Gaussian of the
//! same variance at each sequence of offsets, the quarter-size glow against full size, the tone
//! map's spline against the exposure curve at each number of control points, and the Fresnel
//! terms against the exact equations, with the GPU time of an evaluation of each function.
//! [`glow_rows`], [`size_rows`], [`tonemap_rows`] and [`fresnel_rows`] are the CPU studies (the
//! tests call them too); [`write_sections`] adds the GPU times and appends the tables and plots.

use std::fmt::Write as _;
use std::path::Path;

use downpour_dsl::includes::IncludeLibrary;
use downpour_runtime::vulkan::{Device, DeviceOptions, DeviceSelector};

use super::fresnel::{self, FresnelError};
use super::glow::{self, measure, measure_full_size, Glow, GlowError, KernelDifference, Upsample};
use super::kernel::{Function, ScalarKernel};
use super::render::{self, GlowCost};
use super::tonemap::{self, CurveError};
use crate::report::{io, mib, optional_time, repository, ReportError};
use crate::water::plot::{legend, write_log_log_labelled, PlotLabels, Series};

/// The sequences of offsets of the glow study; the effect's `passes` takes `0 .. passes`.
pub fn sequences() -> Vec<Vec<u32>> {
    vec![
        vec![0, 1],
        vec![0, 1, 2],
        vec![0, 1, 2, 3],
        vec![0, 1, 2, 2, 3],
        vec![0, 1, 2, 3, 4],
        vec![0, 1, 2, 3, 4, 5],
        vec![0, 1, 2, 3, 4, 5, 6],
    ]
}

/// Full-size Kawase chains of the size study, passes.
pub const FULL_SIZE_PASSES: [u32; 2] = [10, 11];
/// Control points of the tone-map study.
pub const CONTROL_POINTS: [usize; 8] = [2, 3, 4, 5, 6, 8, 10, 12];
/// The glow effect's range of `passes`.
pub const PASSES: (u32, u32) = (2, 6);
/// The renders of the glow's cost: frames, sweeps (each setting's time is the smallest of its
/// sweeps'), size.
pub const FRAMES: u32 = 5;
pub const SWEEPS: u32 = 2;
pub const SIZE: [u32; 2] = [1280, 720];
/// The output size memory is given at.
pub const HD: [u64; 2] = [1920, 1080];
/// The kernel's timing: invocations, evaluations chained in each, dispatches.
pub const INVOCATIONS: u32 = 16384;
pub const ITERATIONS: u32 = 512;
pub const REPEATS: u32 = 7;

/// One row of the glow study: a sequence's wide halo alone, B-spline upsample.
#[derive(Clone, Debug)]
pub struct GlowRow {
    pub glow: Glow,
    pub error: GlowError,
}

/// The halo of every sequence of [`sequences`], then the effect's glow (its core mixed in).
pub fn glow_rows() -> Vec<GlowRow> {
    let mut rows: Vec<GlowRow> = sequences()
        .into_iter()
        .map(|s| {
            let glow = Glow::halo(&s, Upsample::BSpline);
            GlowRow { error: measure(&glow), glow }
        })
        .collect();
    let glow = Glow { offsets: glow::USED.to_vec(), core: glow::CORE, up: Upsample::BSpline };
    rows.push(GlowRow { error: measure(&glow), glow });
    rows
}

/// One way to compute the effect's halo (offsets 0 to 3): at quarter size with either upsample,
/// or by Kawase passes at full size.
#[derive(Clone, Debug)]
pub struct SizeRow {
    pub name: String,
    /// Bytes of the glow's three targets at [`HD`].
    pub bytes: u64,
    pub fetches: f64,
    pub variance: f64,
    pub gaussian: KernelDifference,
    /// Against the same glow without the grid: 0 at full size.
    pub grid: KernelDifference,
}

/// The size study.
pub fn size_rows() -> Vec<SizeRow> {
    let quarter = HD[0].div_ceil(4) * HD[1].div_ceil(4) * 8;
    let full = HD[0] * HD[1] * 8;
    let mut rows = Vec::new();
    for (up, name) in
        [(Upsample::BSpline, "quarter, B-spline up (the effect)"), (Upsample::Bilinear, "quarter, bilinear up")]
    {
        let g = Glow::halo(&glow::USED, up);
        let e = measure(&g);
        rows.push(SizeRow {
            name: name.to_owned(),
            bytes: 3 * quarter,
            fetches: g.fetches(),
            variance: e.variance,
            gaussian: e.gaussian,
            grid: e.grid,
        });
    }
    let g = Glow { offsets: glow::USED.to_vec(), core: glow::CORE, up: Upsample::BSpline };
    let e = measure(&g);
    rows.push(SizeRow {
        name: format!("quarter, B-spline up, core {} mixed in (the effect's glow)", glow::CORE),
        bytes: 3 * quarter,
        fetches: g.fetches(),
        variance: e.variance,
        gaussian: e.gaussian,
        grid: e.grid,
    });
    for passes in FULL_SIZE_PASSES {
        let (variance, gaussian) = measure_full_size(passes);
        rows.push(SizeRow {
            name: format!("full size, offsets 0 to {}", passes - 1),
            bytes: 3 * full,
            // Its passes, the mix's two and the combine's scene and glow taps.
            fetches: 4.0 * f64::from(passes) + 2.0 + 2.0,
            variance,
            gaussian,
            grid: KernelDifference::default(),
        });
    }
    rows
}

/// One row of the tone-map study.
#[derive(Clone, Debug)]
pub struct ToneRow {
    pub name: String,
    pub xs: Vec<f64>,
    pub error: CurveError,
}

/// The default points, then [`CONTROL_POINTS`] points on the exposure curve of the fitted rate.
pub fn tonemap_rows(k: f64) -> Vec<ToneRow> {
    let mut rows = vec![ToneRow {
        name: "the defaults".to_owned(),
        xs: tonemap::DEFAULT_X.to_vec(),
        error: tonemap::measure(&tonemap::DEFAULT_X, &tonemap::DEFAULT_Y, k),
    }];
    let on_curve: Vec<f64> = tonemap::DEFAULT_X.iter().map(|&x| tonemap::exposure(k, x)).collect();
    rows.push(ToneRow {
        name: "the defaults' x, y on the curve".to_owned(),
        xs: tonemap::DEFAULT_X.to_vec(),
        error: tonemap::measure(&tonemap::DEFAULT_X, &on_curve, k),
    });
    for n in CONTROL_POINTS {
        let (xs, ys) = tonemap::points_on_curve(n, k);
        rows.push(ToneRow { name: format!("{n} on the curve"), error: tonemap::measure(&xs, &ys, k), xs });
    }
    rows
}

/// One row of the Fresnel study.
#[derive(Clone, Debug)]
pub struct FresnelRow {
    pub name: String,
    pub index: f64,
    pub function: Function,
    pub error: FresnelError,
}

/// Schlick's with the library's F0 and the exact one, and the power form at the street's
/// powers, against water; Schlick's with the glass material's F0 against glass.
pub fn fresnel_rows() -> Vec<FresnelRow> {
    let mut rows = Vec::new();
    let schlick = |name: String, index: f64, f0: f64| FresnelRow {
        name,
        index,
        function: Function::Schlick { f0: f0 as f32 },
        error: fresnel::measure(index, |c| fresnel::schlick(f0, c)),
    };
    rows.push(schlick(
        format!("Schlick, F0 = {} (`FRESNEL_F0_WATER`)", fresnel::F0_WATER),
        fresnel::WATER,
        fresnel::F0_WATER,
    ));
    let exact_f0 = fresnel::f0(fresnel::WATER);
    rows.push(schlick(format!("Schlick, F0 = {exact_f0:.4} (exact)"), fresnel::WATER, exact_f0));
    for p in fresnel::POWERS {
        rows.push(FresnelRow {
            name: format!("power {p}, bias {}, scale 1", fresnel::POWER_BIAS),
            index: fresnel::WATER,
            function: Function::Power { power: p as f32, bias: fresnel::POWER_BIAS as f32, scale: 1.0 },
            error: fresnel::measure(fresnel::WATER, |c| fresnel::power_term(p, fresnel::POWER_BIAS, 1.0, c)),
        });
    }
    rows.push(schlick(
        format!("Schlick, F0 = {} (`glass.toml`)", fresnel::F0_GLASS),
        fresnel::GLASS,
        fresnel::F0_GLASS,
    ));
    rows
}

/// [`crate::report::sci`], with an exact 0 (a full-size glow's grid error) as `0`.
fn sci(v: f64) -> String {
    if v == 0.0 {
        "0".to_owned()
    } else {
        crate::report::sci(v)
    }
}

/// `a`, `a and b`, `a, b and c`.
fn and_list<'a>(items: impl Iterator<Item = &'a str>) -> String {
    let items: Vec<&str> = items.collect();
    match items.split_last() {
        None => String::new(),
        Some((last, [])) => (*last).to_owned(),
        Some((last, rest)) => format!("{} and {last}", rest.join(", ")),
    }
}

fn sequence(offsets: &[u32]) -> String {
    offsets.iter().map(u32::to_string).collect::<Vec<_>>().join(", ")
}

/// Runs the post studies and appends their sections to `md`, the plots into `out`; the GPU
/// times on `device`, from the plane scene rendered with the glow and from the scalar kernel
/// compiled against the include library `includes` (the folder; the library is the
/// repository's that holds it).
pub fn write_sections(
    md: &mut String,
    out: &Path,
    device: &Device,
    includes: &Path,
    command: &str,
) -> Result<(), ReportError> {
    let root = repository(includes);
    let settings: Vec<u32> = (PASSES.0..=PASSES.1).collect();
    let costs = render::glow_costs(device, root, &settings, SWEEPS, FRAMES, SIZE)?;
    write_glow_section(md, out, command, &device.info().name, &costs)?;
    let includes = IncludeLibrary::load(includes, &includes.to_string_lossy()).map_err(ReportError::Shader)?;
    let includes = &includes;
    write_size_section(md, command);
    let gradient = super::gradient::before_and_after(device, root)?;
    write_banding_section(md, command, &device.info().name, gradient);
    // The kernels are timed on a device of their own, of the same name: on lavapipe, a device
    // that has rendered frames no longer brackets a dispatch with its timestamps (the report's
    // renders, the glow's above and the reflections' before it, come first).
    let options = DeviceOptions { selector: DeviceSelector::Name(device.info().name.clone()), ..Default::default() };
    let timing = Device::new(options)?;
    let device = &timing;
    let mut kernel = ScalarKernel::new(device, includes)?;
    let mut time = |f: Function, range: f32| kernel.ns_per_eval(device, f, range, INVOCATIONS, ITERATIONS, REPEATS);
    let (k, _) = tonemap::fit_exposure();
    let spline =
        Function::ToneSpline { px: tonemap::DEFAULT_X.map(|v| v as f32), py: tonemap::DEFAULT_Y.map(|v| v as f32) };
    let norm = 1.0 / (1.0 - (-k * tonemap::WHITE).exp());
    let tone_ns = [
        time(spline, tonemap::WHITE as f32)?,
        time(Function::Exposure { k: k as f32, norm: norm as f32 }, tonemap::WHITE as f32)?,
    ];
    let rows = fresnel_rows();
    let mut fresnel_ns = Vec::new();
    for r in &rows {
        fresnel_ns.push(time(r.function, 1.0)?);
    }
    let exact_ns = time(Function::Exact { eta: fresnel::WATER as f32 }, 1.0)?;
    let resolution = time(Function::Baseline, 1.0)?.map(f64::abs);
    let name = device.info().name.clone();
    write_tonemap_section(md, out, command, &name, k, tone_ns, resolution)?;
    write_fresnel_section(md, command, &name, &rows, &fresnel_ns, exact_ns, resolution);
    Ok(())
}

fn write_banding_section(
    md: &mut String,
    command: &str,
    device: &str,
    (before, after): (super::gradient::GradientBanding, super::gradient::GradientBanding),
) {
    use super::banding::{self, Format};
    use super::gradient;
    let _ = writeln!(md, "## Post: the HDR target's format against banding\n");
    let _ = writeln!(
        md,
        "The scene's radiance is stored in the HDR target over the range {} (`frame.hdr.y`), tone-mapped by the \
         default spline and stored as 8-bit sRGB (`studies/src/post/banding.rs`, f64 with each format's rounding). \
         The ramp: radiance from 0 to {} over {} pixels, the dark part of the frame (the corner's ambient is 0.03 \
         to 0.05), which the display shows as codes 0 to {}. *Widest run*: the widest run of equal display codes \
         along the ramp, where the radiance changes at every pixel (the issue's metric); the exact pipeline's is the \
         display's own. *Largest jump*: the most display codes between neighbouring pixels. *Darkest shown*: the \
         least radiance that displays as anything but black. *Dither*: the mean over the ramp of \
         |display − exact| in codes, rounded plainly, and for the mean over {} pixels of the tone map's dither \
         (`dither_srgb8`, one step of the stored code). The choice is `rgba16f` (with the dither on): 8 bytes a \
         pixel, its copies and versions sharing images in the frame graph. Reproduce: `{command}`.\n",
        banding::HDR_RANGE,
        banding::RAMP_TOP,
        banding::RAMP_PIXELS,
        banding::display(banding::RAMP_TOP, None),
        banding::DITHER_FRAMES,
    );
    let _ = writeln!(
        md,
        "| HDR target | bytes / pixel | MB at 1080p | widest run (pixels) | largest jump (codes) | display levels | \
         darkest shown | error plain (codes) | error, dithered mean (codes) |"
    );
    let _ = writeln!(md, "|---|---:|---:|---:|---:|---:|---:|---:|---:|");
    let exact = banding::banding(None);
    let _ = writeln!(
        md,
        "| exact (f64) | – | – | {} | {} | {} | {} | 0 | – |",
        exact.widest_run,
        exact.largest_jump,
        exact.levels,
        sci(exact.darkest_shown)
    );
    for f in Format::ALL {
        let b = banding::banding(Some(f));
        let (plain, dithered) = banding::dither_error(f);
        let _ = writeln!(
            md,
            "| {} | {} | {:.1} | {} | {} | {} | {} | {:.3} | {:.3} |",
            f.name(),
            f.bytes_per_pixel(),
            f64::from(f.bytes_per_pixel()) * 1920.0 * 1080.0 / 1e6,
            b.widest_run,
            b.largest_jump,
            b.levels,
            sci(b.darkest_shown),
            plain,
            dithered
        );
    }
    let _ = writeln!(
        md,
        "\nOn the device: `{}` (a white, dry plane under one dynamic point light, nothing else) rendered on \
         **{device}** at {}×{} with the library (`rgba16f`) and with a copy of it whose scene target and copies \
         are `rgb10a2` (`studies/src/post/gradient.rs`); over the frame's dark part (green codes below {}), the \
         largest jump between horizontal neighbours and the distinct codes shown, the tone map's dither on in \
         both.\n",
        gradient::SCENE_FILE,
        gradient::SIZE[0],
        gradient::SIZE[1],
        gradient::DARK,
    );
    let _ = writeln!(md, "| HDR target | largest jump (codes) | levels | dark pixels |");
    let _ = writeln!(md, "|---|---:|---:|---:|");
    for (name, b) in [("rgb10a2 (before)", before), ("rgba16f (the library)", after)] {
        let _ = writeln!(md, "| {name} | {} | {} | {} |", b.largest_jump, b.levels, b.dark_pixels);
    }
    let _ = writeln!(
        md,
        "\nWhat it does not show: colour (a grey ramp), exposure, the glow added before the tone map, filtering of \
         the target, and the GPU's own rounding (the mirror is f64; the device rounds to nearest even as modelled). \
         The 11-bit float would halve the memory but has no alpha, where the frame keeps its glow amount.\n"
    );
}

fn write_glow_section(
    md: &mut String,
    out: &Path,
    command: &str,
    device: &str,
    costs: &[Option<GlowCost>],
) -> Result<(), ReportError> {
    let cost = |g: &Glow| {
        // The renders run the effect as it is, its core mixed in: one render a count of passes.
        let plain = g.offsets.iter().enumerate().all(|(i, &o)| o as usize == i);
        costs.iter().flatten().find(|c| plain && c.passes as usize == g.offsets.len())
    };
    let gpu = |g: &Glow, of: fn(&GlowCost) -> f64| cost(g).map_or("–".to_owned(), |c| format!("{:.2}", of(c)));
    let rows = glow_rows();
    let _ = writeln!(md, "## Post: the Kawase glow against the Gaussian of the same variance\n");
    let _ = writeln!(
        md,
        "The glow (`materials/post/glow.effect.toml`, chapter section 3.4) downsamples the glow-weighted scene to a \
         quarter in each dimension (the mean of the 4×4 pixels of a texel), blurs it by Kawase passes at offsets \
         0, 1, 2, 3 (four bilinear taps at ±(i + ½) texels on both axes: on one axis a quarter of each of the \
         texels q − i − 1, q − i, q + i, q + i + 1), mixes the result after the first pass (the core) with the one \
         after the last (the halo), `core` = {} of the former, and adds it back through a cubic B-spline from four \
         bilinear taps. Mirrored on the CPU in f64 as one linear operator (`studies/src/post/glow.rs`), the glow's \
         response to a point light is the mix of two separable kernels; a pass at offset i has variance \
         i² + i + ½ texels², the B-spline adds ⅓ (its samples at a texel's four pixels keep its moments exactly) and \
         the box none at a fixed phase, so one axis's variance is 16 · (Σ (i² + i + ½) + ⅓) scene pixels², which \
         the kernels' own second moments match at every row. Each sequence's halo alone (`core` = 0) against the \
         sampled 2-D Gaussian of the same variance centred on the response's mean: the largest |Δ| over the \
         Gaussian's peak, the L1 of Δ over the Gaussian's total and the L2 over its L2, over every pixel of the \
         response's window (±6σ past its support). The last row is the effect's glow, core and halo mixed, against \
         the same mix of the two Gaussians of their variances (the glow is peaked on purpose: a single Gaussian of \
         its variance is not its reference). *Fetches*: texture reads a scene pixel, the blur passes alone (four a \
         quarter-size texel a pass, 1/16 of a pixel each) and the whole effect (the downsample's 16 a texel, the \
         mix's two, the combine's scene tap and four glow taps). The offsets 0, 1, 2, 2, 3 are Kawase's own five \
         passes; the effect's `passes` parameter takes 0 to passes − 1, for 2 to 6 passes. *GPU*: the plane test \
         scene (`{}`) rendered by the runtime on **{device}** at {}×{} with the glow at each `passes`, {FRAMES} \
         frames, the median over the frames of each pass's timestamps, the smaller of {SWEEPS} sweeps: the Kawase \
         passes together, and the whole effect (downsample, passes, mix, combine) a frame, the renders running the \
         effect as it is (its core mixed in); – where the effect \
         takes no such setting. Reproduce: `{command}`.\n",
        glow::CORE,
        render::SCENE_FILE,
        SIZE[0],
        SIZE[1],
    );
    let _ = writeln!(
        md,
        "| offsets | passes | fetches / pixel: blur | whole effect | σ (pixels) | variance (pixels²) | closed form | \
         max \\|Δ\\| / peak | L1 / total | L2 / L2 | GPU ms: passes | GPU ms: effect |"
    );
    let _ = writeln!(md, "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    for r in &rows {
        let g = &r.glow;
        let label = if g.core > 0.0 {
            format!("{} + core {} (the effect)", sequence(&g.offsets), g.core)
        } else if g.offsets == glow::USED {
            format!("{} (the effect's halo)", sequence(&g.offsets))
        } else {
            sequence(&g.offsets)
        };
        let closed = if g.core > 0.0 {
            (1.0 - g.core) * glow::response_variance(&g.offsets) + g.core * glow::response_variance(&g.offsets[..1])
        } else {
            glow::response_variance(&g.offsets)
        };
        let e = &r.error;
        let _ = writeln!(
            md,
            "| {label} | {} | {:.3} | {:.3} | {:.2} | {:.2} | {:.2} | {} | {} | {} | {} | {} |",
            g.offsets.len(),
            g.blur_fetches(),
            g.fetches(),
            e.variance.sqrt(),
            e.variance,
            closed,
            sci(e.gaussian.max),
            sci(e.gaussian.l1),
            sci(e.gaussian.l2),
            gpu(g, |c| c.blur_ms),
            gpu(g, |c| c.effect_ms),
        );
    }
    let _ = writeln!(md);

    let halos: Vec<&GlowRow> = rows.iter().filter(|r| r.glow.core == 0.0).collect();
    // The sequences 0 to n − 1.
    let plain: Vec<&GlowRow> =
        halos.iter().copied().filter(|r| r.glow.offsets.windows(2).all(|w| w[1] == w[0] + 1)).collect();
    let series = vec![
        Series {
            name: "max |Δ| / peak, offsets 0 to n − 1".into(),
            points: plain.iter().map(|r| (r.glow.blur_fetches(), r.error.gaussian.max)).collect(),
        },
        Series {
            name: "L2 / L2, offsets 0 to n − 1".into(),
            points: plain.iter().map(|r| (r.glow.blur_fetches(), r.error.gaussian.l2)).collect(),
        },
    ];
    let path = out.join("accuracy-post-glow.png");
    let labels = PlotLabels {
        title: "Kawase halo against the Gaussian of its variance",
        x: "texture fetches a scene pixel, the blur passes",
        y: "distance from the Gaussian",
    };
    let (xd, yd) = write_log_log_labelled(&path, &series, &labels).map_err(io(&path))?;
    let _ = writeln!(md, "![glow error against fetches](accuracy-post-glow.png)\n");
    let _ = writeln!(
        md,
        "*The halo's distance from the Gaussian of its variance against the blur's fetches a scene pixel, one point \
         per number of passes (offsets 0 to n − 1, n = 2 to 7), log-log: x from 1e{} to 1e{}, y from 1e{} to 1e{}, a \
         grey line per decade. Series: {}. Reproduce: `{command}`.*\n",
        xd.0,
        xd.1,
        yd.0,
        yd.1,
        legend(&series)
    );

    let find = |offsets: &[u32]| halos.iter().find(|r| r.glow.offsets == offsets);
    let mut reading = String::from("Reading it: ");
    if let (Some(used), Some(two), Some(seven)) =
        (find(&glow::USED), find(&[0, 1]), halos.iter().max_by_key(|r| r.glow.offsets.len()))
    {
        let _ = write!(
            reading,
            "the effect's four passes make a halo of σ = {:.1} scene pixels whose shape is {} of the Gaussian's peak \
             from it at most ({} in L1); two passes are {} and {}, {} passes {} and {}. ",
            used.error.variance.sqrt(),
            sci(used.error.gaussian.max),
            sci(used.error.gaussian.l1),
            sci(two.error.gaussian.max),
            sci(two.error.gaussian.l1),
            seven.glow.offsets.len(),
            sci(seven.error.gaussian.max),
            sci(seven.error.gaussian.l1),
        );
        let falls = |f: fn(&KernelDifference) -> f64| {
            plain.windows(2).all(|w| f(&w[1].error.gaussian) < f(&w[0].error.gaussian))
        };
        let _ = write!(
            reading,
            "{}Each pass adds a quarter of a fetch a pixel, but the widths grow as the passes do (the variance as the \
             cube of their number), so the halo widens far faster than it smooths: the number of passes is the \
             artist's choice of width, the distance from the Gaussian a by-product. ",
            {
                let norms =
                    [("largest difference", falls(|d| d.max)), ("L1", falls(|d| d.l1)), ("L2", falls(|d| d.l2))];
                let name = |f: bool| and_list(norms.iter().filter(|n| n.1 == f).map(|n| n.0));
                match (name(true), name(false)) {
                    (t, f) if f.is_empty() => format!("Of the three norms, the {t} all fall at every pass added. "),
                    (t, f) if t.is_empty() => format!("None of the {f} falls at every pass added. "),
                    (t, f) => format!(
                        "Of the three norms, the {t} falls at every pass added, the {f} not always: a sum whose last \
                         pass is much wider than the others is dominated by that pass, and its four taps show. "
                    ),
                }
            }
        );
    }
    let timed: Vec<&GlowCost> = costs.iter().flatten().collect();
    if let (Some(lo), Some(hi)) = (timed.first(), timed.last()) {
        if hi.passes > lo.passes {
            let per_pass = (hi.blur_ms - lo.blur_ms) / f64::from(hi.passes - lo.passes);
            let _ = write!(
                reading,
                "On the GPU each pass added costs about {per_pass:.2} ms a frame at {}×{} (the passes {:.2} ms at {}, \
                 {:.2} ms at {}), the whole effect {:.2} to {:.2} ms{}. ",
                SIZE[0],
                SIZE[1],
                lo.blur_ms,
                lo.passes,
                hi.blur_ms,
                hi.passes,
                lo.effect_ms,
                hi.effect_ms,
                match (lo.effect_ms > 2.0 * lo.blur_ms, timed.windows(2).all(|w| w[1].effect_ms >= w[0].effect_ms)) {
                    (true, true) => {
                        ": most of the effect is its full-size work (the downsample's reads of every scene pixel and \
                         the combine's four taps and its rounding), so the number of passes moves its cost little"
                    }
                    (true, false) => {
                        ": most of the effect is its full-size work (the downsample's reads of every scene pixel and \
                         the combine's four taps and its rounding), so the number of passes moves its cost little; \
                         the whole effect's figures do not grow at every pass, the timing noise of a CPU device on a \
                         shared machine"
                    }
                    _ => "",
                }
            );
        }
    }
    if let (Some(k5), Some(n5)) = (find(&[0, 1, 2, 2, 3]), find(&[0, 1, 2, 3, 4])) {
        let _ = write!(
            reading,
            "Kawase's five passes (0, 1, 2, 2, 3) reach σ = {:.1} at {} L1, against {:.1} at {} for 0 to 4. ",
            k5.error.variance.sqrt(),
            sci(k5.error.gaussian.l1),
            n5.error.variance.sqrt(),
            sci(n5.error.gaussian.l1)
        );
    }
    let _ = writeln!(
        md,
        "{reading}Not modelled: the half-float rounding of the quarter-size targets between the passes, the \
         stochastic rounding of the sum into the 10-bit HDR target, the device's sub-texel precision of the bilinear \
         weights, the clamp at the screen's edges, the threshold and glow amounts. Not shown: GPU time on other \
         devices and sizes, where a quarter-size pass's fixed cost weighs differently.\n"
    );
    Ok(())
}

fn write_size_section(md: &mut String, command: &str) {
    let rows = size_rows();
    let _ = writeln!(md, "## Post: the quarter-size glow against full size\n");
    let _ = writeln!(
        md,
        "The same halo (offsets 0 to 3) three ways, and the effect's glow (its core mixed in) at quarter size. \
         *Quarter size*, as the effect computes it, brought back by its \
         cubic B-spline or by one bilinear tap. The glow *without the grid* is its reference for what the quarter \
         size costs: the response to a point averaged over the point's sixteen places in its 4×4 block and centred \
         on it, the same kernel at full size (the box and the upsample as filters); the quarter-size response does \
         not follow a light across its block (it stays put, then jumps four pixels), and *grid* is its distance from \
         the reference centred on the light, worst over the places (max |Δ| over the peak, L1 over the total). \
         *Full size*: Kawase passes at offsets 0 to n − 1 on the scene's pixels, no grid, n chosen to bracket the \
         quarter-size halo's variance. Memory: the glow's three half-float targets (rgba16f, 8 bytes a texel) at \
         {}×{}; fetches a scene pixel as above (at full size, four a pass, the mix's two, the combine's two). \
         *Gaussian*: against the Gaussian of the row's own variance. Reproduce: `{command}`.\n",
        HD[0], HD[1]
    );
    let _ = writeln!(
        md,
        "| glow | memory at {}×{} | fetches / pixel | σ (pixels) | Gaussian: max \\|Δ\\| / peak | Gaussian: L1 | grid: max \\|Δ\\| / peak | grid: L1 |",
        HD[0], HD[1]
    );
    let _ = writeln!(md, "|---|---:|---:|---:|---:|---:|---:|---:|");
    for r in &rows {
        let _ = writeln!(
            md,
            "| {} | {} | {:.2} | {:.2} | {} | {} | {} | {} |",
            r.name,
            mib(r.bytes),
            r.fetches,
            r.variance.sqrt(),
            sci(r.gaussian.max),
            sci(r.gaussian.l1),
            sci(r.grid.max),
            sci(r.grid.l1)
        );
    }
    let mut reading = String::from("\nReading it: ");
    let full = rows.iter().find(|r| r.name.starts_with("full size"));
    if let (Some(q), Some(b), Some(f)) = (rows.first(), rows.get(1), full) {
        let _ = write!(
            reading,
            "the quarter size takes 1/16 of the memory ({} against {}) and {:.1}× fewer fetches than the nearest \
             full-size chain; what it costs is the grid: a point light's halo is up to {} of its peak ({} in L1) off \
             the shift-invariant halo centred on it, as it moves across a block. The bilinear upsample is cheaper by \
             three fetches a pixel but {} off ({} in L1): its response is creased at every texel centre, the \
             diamonds the combine's comment names, where the B-spline's is smooth. ",
            mib(q.bytes),
            mib(f.bytes),
            f.fetches / q.fetches,
            sci(q.grid.max),
            sci(q.grid.l1),
            sci(b.grid.max),
            sci(b.grid.l1),
        );
    }
    if let Some(m) = rows.get(2) {
        let _ = write!(
            reading,
            "The effect's glow, its narrow core mixed in, is {} of its peak off ({} in L1): the core's σ of about \
             four pixels is barely more than the 1.5 pixels the response can lie off the light, so the grid is what \
             a small bright bulb's core shows as it moves. ",
            sci(m.grid.max),
            sci(m.grid.l1)
        );
    }
    let _ = writeln!(
        md,
        "{reading}Not shown: the half-float rounding (the same at both sizes), a halo's grid on moving lights seen \
         as flicker over frames (the L1 here is its size), and GPU time.\n"
    );
}

fn write_tonemap_section(
    md: &mut String,
    out: &Path,
    command: &str,
    device: &str,
    k: f64,
    tone_ns: [Option<f64>; 2],
    resolution: Option<f64>,
) -> Result<(), ReportError> {
    let (_, miss) = tonemap::fit_exposure();
    let rows = tonemap_rows(k);
    let _ = writeln!(md, "## Post: the tone map's spline against the exposure curve\n");
    let _ = writeln!(
        md,
        "The tone map (`materials/post/tonemap.effect.toml`, chapter section 3.3.2) takes luminance through \
         `tonemap_spline_curve` of `includes/hdr.glsl`, a monotone cubic Hermite spline through four artist-placed \
         points (Fritsch and Butland's tangents). Neither the chapter nor the effect's docs name the curve the \
         default points approximate; they lie on the exposure curve E(x) = (1 − e^(−kx)) / (1 − e^(−16k)) (through \
         0 and the lightmaps' ceiling of 16) at k = {k:.4}, within {miss:.4} of both interior points, which is \
         taken here as the reference. The spline mirrored in f64 for any number of points \
         (`studies/src/post/tonemap.rs`; with four, the shader's arithmetic, which the tests check on the device), \
         against E in output code values: the display target is 8-bit sRGB, so the difference of the sRGB-encoded \
         values times 255 (times 1023 for a 10-bit output), the largest and the mean over 4096 inputs spaced \
         evenly in log from 2⁻¹² to 16 (every stop alike) and 0. Rows: the library's defaults; the defaults' x with \
         y on E; and n points on E, 0 then n − 1 spaced evenly in log from 1/8 to 16. Cost: the GPU ns of one \
         evaluation on **{device}** (`studies/src/post/kernel.rs`: the library's function compiled from the \
         include library, {ITERATIONS} chained evaluations in each of {INVOCATIONS} invocations, the fastest of \
         {REPEATS} dispatches of each, taken in turn with a chain that returns its input, whose time is \
         subtracted; that chain timed against itself differs by {} ns, the resolution; on a device opened for the \
         timings, since on lavapipe one that has rendered frames stops bracketing a dispatch with its timestamps): the four-point spline {} \
         ns, E itself {} ns. Reproduce: `{command}`.\n",
        optional_time(resolution),
        optional_time(tone_ns[0]),
        optional_time(tone_ns[1]),
    );
    let _ = writeln!(
        md,
        "| control points | x | max \\|Δ\\| (8-bit codes) | at input | mean (8-bit) | max (10-bit codes) | mean (10-bit) | max \\|Δ\\| (linear) |"
    );
    let _ = writeln!(md, "|---|---|---:|---:|---:|---:|---:|---:|");
    for r in &rows {
        let xs = r.xs.iter().map(|x| format!("{x:.3}")).collect::<Vec<_>>().join(", ");
        let e = &r.error;
        let _ = writeln!(
            md,
            "| {} | {} | {:.2} | {:.3} | {:.3} | {:.2} | {:.3} | {} |",
            r.name,
            if r.xs.len() > 6 { format!("{} points", r.xs.len()) } else { xs },
            e.max_8,
            e.at,
            e.mean_8,
            e.max_10,
            e.mean_10,
            sci(e.max_linear)
        );
    }
    let series = vec![
        Series {
            name: "max 8-bit codes".into(),
            points: rows.iter().skip(2).map(|r| (r.xs.len() as f64, r.error.max_8)).collect(),
        },
        Series {
            name: "mean 8-bit codes".into(),
            points: rows.iter().skip(2).map(|r| (r.xs.len() as f64, r.error.mean_8)).collect(),
        },
    ];
    let path = out.join("accuracy-post-tonemap.png");
    let labels = PlotLabels {
        title: "Tone-map spline against the exposure curve",
        x: "control points on the curve",
        y: "8-bit sRGB codes",
    };
    let (xd, yd) = write_log_log_labelled(&path, &series, &labels).map_err(io(&path))?;
    let _ = writeln!(md, "\n![tone-map spline error against control points](accuracy-post-tonemap.png)\n");
    let _ = writeln!(
        md,
        "*The spline's distance from the exposure curve in 8-bit codes against its number of control points on the \
         curve, log-log: x from 1e{} to 1e{}, y from 1e{} to 1e{}, a grey line per decade. Series: {}. Reproduce: \
         `{command}`.*\n",
        xd.0,
        xd.1,
        yd.0,
        yd.1,
        legend(&series)
    );
    let mut reading = String::from("Reading it: ");
    if let (Some(d), Some(on)) = (rows.first(), rows.get(1)) {
        let _ = write!(
            reading,
            "the default spline is {:.1} 8-bit codes from the exposure curve at most ({:.2} on average); with the same \
             x and y on the curve, {:.1} ({:.2}): most of the distance is the spline between its points, not where \
             the artist put them. ",
            d.error.max_8, d.error.mean_8, on.error.max_8, on.error.mean_8
        );
    }
    if let Some(first_within) = rows.iter().skip(2).find(|r| r.error.max_8 < 0.5) {
        let _ = write!(
            reading,
            "It takes {} points on the curve to stay within half an 8-bit code everywhere. ",
            first_within.xs.len()
        );
    }
    if let (Some(four), Some(last)) = (rows.iter().skip(2).find(|r| r.xs.len() == 4), rows.last()) {
        let _ = write!(
            reading,
            "Four points on the curve are {:.1} codes from it at most, {:.2} on average; {} are {:.1} and {:.2}{}. ",
            four.error.max_8,
            four.error.mean_8,
            last.xs.len(),
            last.error.max_8,
            last.error.mean_8,
            if last.error.at < 0.125 {
                format!(
                    ", their largest difference at an input of {:.3}, in the first span (0 to 1/8, the same in every \
                     row), where the sRGB encoding's steep toe magnifies the spline's end tangent: more points \
                     further up do not help there",
                    last.error.at
                )
            } else {
                String::new()
            }
        );
    }
    let _ = writeln!(
        md,
        "{reading}The spline is the artist's curve, not an approximation the library must make: the figures say how \
         far four points are from a smooth filmic curve, not an error on screen. Not shown: the luminance path's \
         colour scaling and clamp, exposure, the dither, f32 rounding.\n"
    );
    Ok(())
}

fn write_fresnel_section(
    md: &mut String,
    command: &str,
    device: &str,
    rows: &[FresnelRow],
    costs: &[Option<f64>],
    exact_ns: Option<f64>,
    resolution: Option<f64>,
) {
    let _ = writeln!(md, "## Shading: the Fresnel terms against the exact equations\n");
    let _ = writeln!(
        md,
        "`includes/fresnel.glsl` gives Schlick's F0 + (1 − F0)(1 − c)⁵ (the water's `FRESNEL_F0_WATER` = {}, used by \
         the rain and its composite; the glass material's 0.04) and the chapter's artist form \
         saturate(bias + scale (1 − c)^power), which the street materials call with bias {} and scale the wetness \
         (1 here: a surface under a film of water) at powers of 3 to 6. Against the exact Fresnel reflectance of a \
         dielectric for unpolarised light from air (`studies/src/post/fresnel.rs`), water n = {} (F0 = {:.4}) and \
         glass n = {}: the largest |Δ| over c = cos θ in [0, 1] on a grid of {} and where it is (θ), and the mean \
         |Δ| three ways: c even, which is even in solid angle over the hemisphere; weighted by 2c, the projected \
         solid angle (what an evenly lit surface reflects); and θ even. Cost: GPU ns of one evaluation on \
         **{device}**, measured as for the tone map (resolution {} ns: a smaller difference is noise); the exact \
         equations {} ns. Reproduce: `{command}`.\n",
        fresnel::F0_WATER,
        fresnel::POWER_BIAS,
        fresnel::WATER,
        fresnel::f0(fresnel::WATER),
        fresnel::GLASS,
        fresnel::SAMPLES,
        optional_time(resolution),
        optional_time(exact_ns),
    );
    let _ = writeln!(
        md,
        "| term | against | max \\|Δ\\| | at θ | mean: solid angle | mean: projected | mean: angle | GPU ns / eval |"
    );
    let _ = writeln!(md, "|---|---|---:|---:|---:|---:|---:|---:|");
    for (r, c) in rows.iter().zip(costs) {
        let e = &r.error;
        let _ = writeln!(
            md,
            "| {} | n = {} | {:.4} | {:.1}° | {:.4} | {:.4} | {:.4} | {} |",
            r.name,
            r.index,
            e.max,
            e.at.clamp(0.0, 1.0).acos().to_degrees(),
            e.mean_solid,
            e.mean_projected,
            e.mean_angle,
            optional_time(*c)
        );
    }
    let mut reading = String::from("\nReading it: ");
    if let (Some(s), Some(x)) = (rows.first(), rows.get(1)) {
        let _ = write!(
            reading,
            "Schlick's is within {:.4} of the exact reflectance of water everywhere ({:.4} with the exact F0; the \
             library's 0.02 is {:.4} low at normal incidence), largest near grazing, where the exact curve rises \
             later and more steeply. ",
            s.error.max,
            x.error.max,
            fresnel::f0(fresnel::WATER) - fresnel::F0_WATER
        );
    }
    let powers: Vec<&FresnelRow> = rows.iter().filter(|r| matches!(r.function, Function::Power { .. })).collect();
    if let (Some(lo), Some(hi)) = (
        powers.iter().min_by(|a, b| a.error.mean_solid.total_cmp(&b.error.mean_solid)),
        powers.iter().max_by(|a, b| a.error.mean_solid.total_cmp(&b.error.mean_solid)),
    ) {
        let _ = write!(
            reading,
            "The power form is an artist's sheen, not Fresnel: its bias of {} doubles water's F0, and its mean \
             distance runs from {:.4} ({}) to {:.4} ({}){}. ",
            fresnel::POWER_BIAS,
            lo.error.mean_solid,
            lo.name,
            hi.error.mean_solid,
            hi.name,
            match rows.first() {
                Some(s) if lo.error.mean_solid < s.error.mean_solid => format!(
                    "; at power {} it happens to come closer to water than Schlick's ({:.4} at most against {:.4})",
                    match lo.function {
                        Function::Power { power, .. } => power,
                        _ => 0.0,
                    },
                    lo.error.max,
                    s.error.max
                ),
                _ => String::new(),
            }
        );
    }
    let schlick_ns: Vec<f64> = rows
        .iter()
        .zip(costs)
        .filter(|(r, _)| matches!(r.function, Function::Schlick { .. }))
        .filter_map(|(_, c)| *c)
        .collect();
    let power_ns: Vec<f64> = rows
        .iter()
        .zip(costs)
        .filter(|(r, _)| matches!(r.function, Function::Power { .. }))
        .filter_map(|(_, c)| *c)
        .collect();
    let span = |v: &[f64]| (v.iter().copied().fold(f64::MAX, f64::min), v.iter().copied().fold(f64::MIN, f64::max));
    if let (false, false, Some(exact)) = (schlick_ns.is_empty(), power_ns.is_empty(), exact_ns) {
        let ((s0, s1), (p0, p1)) = (span(&schlick_ns), span(&power_ns));
        let _ = write!(
            reading,
            "On this device Schlick's costs {s0:.2} to {s1:.2} ns an evaluation, the power form's `pow` {p0:.2} to \
             {p1:.2} (the same work at every power: the spread is the noise), the exact equations {exact:.2}. "
        );
    }
    let _ = writeln!(
        md,
        "{reading}Not modelled: f32, wetness below 1 (the power form scales with it), polarisation, absorbing media \
         (the metals' Schlick with a colour F0 has no dielectric reference), and the cost inside a material, where \
         the term's few ALU operations overlap the texture reads.\n"
    );
}
