//! The reflection sections of `downpour report accuracy`: the streak against the Gaussian of
//! the same variance with its GPU time at each taps and spacing, and the half-size reflection
//! buffer against a full-size one (the scene rendered both ways, and sharp shapes on the CPU).
//! [`streak_rows`] and [`resample_rows`] are the CPU studies (the tests call them too);
//! [`write_sections`] adds the renders and appends the tables and the plot.

use std::fmt::Write as _;
use std::path::Path;

use downpour_dsl::build::load_effects;
use downpour_dsl::effect::Effect;
use downpour_runtime::render::RenderOutput;
use downpour_runtime::vulkan::Device;

use super::render::{self, StreakCost, Variant, EFFECT, FULL_EFFECT, STREAK_PASSES};
use super::resample::{self, half_against_full, Downsample, ResampleError};
use super::streak::{measure, Streak, StreakError};
use crate::report::{io, mib, optional_time, repository, sci, ReportError};
use crate::water::plot::{legend, write_log_log, Series};

/// Taps a side of the study.
pub const TAPS: [u32; 6] = [2, 4, 6, 8, 12, 16];
/// The reach, in σ, of the second spacing rule (`spacing = REACH · σ / taps`).
pub const REACH: f64 = 3.0;
/// Frames of each render, and their size.
pub const FRAMES: u32 = 5;
/// Sweeps of the streak's renders (each setting's time is the smallest of its sweeps').
pub const SWEEPS: u32 = 2;
pub const SIZE: [u32; 2] = [1280, 720];
/// The output size the memory is given at.
pub const HD: [u32; 2] = [1920, 1080];

/// How a row's spacing is chosen.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SpacingRule {
    /// The effect's default spacing.
    Default,
    /// `REACH · σ / taps`: the taps cover ±3σ.
    Covering,
}

/// One row of the streak study.
#[derive(Clone, Debug)]
pub struct StreakRow {
    pub rule: SpacingRule,
    pub streak: Streak,
    pub error: StreakError,
}

/// The streak study at σ = `default.sigma`: [`TAPS`] at the default spacing, then at
/// [`SpacingRule::Covering`].
pub fn streak_rows(default: &Streak) -> Vec<StreakRow> {
    let mut rows = Vec::new();
    for rule in [SpacingRule::Default, SpacingRule::Covering] {
        for &taps in &TAPS {
            let streak = match rule {
                SpacingRule::Default => Streak { taps, ..*default },
                SpacingRule::Covering => Streak::covering(default.sigma, taps, REACH),
            };
            rows.push(StreakRow { rule, streak, error: measure(&streak) });
        }
    }
    rows
}

/// Every reflector of [`resample::shapes`] and all of them together, through the half-size
/// path (`streak`, half-size texels) against the full-size one, both ways to half size.
pub fn resample_rows(streak: &Streak) -> Vec<(String, ResampleError, ResampleError)> {
    resample::shapes()
        .into_iter()
        .chain([resample::scene()])
        .map(|s| {
            let name = s.name.to_owned();
            (name, half_against_full(&s, streak, Downsample::Box), half_against_full(&s, streak, Downsample::Point))
        })
        .collect()
}

/// Runs the reflection studies and appends their sections to `md`, the plot into `out`: the
/// CPU studies, the reflection scene rendered on `device` (the library in the repository that
/// holds `includes`).
pub fn write_sections(
    md: &mut String,
    out: &Path,
    device: &Device,
    includes: &Path,
    command: &str,
) -> Result<(), ReportError> {
    let root = repository(includes);
    let effect = render::library_effect(root)?;
    let default = render::default_streak(&effect);
    let rows = streak_rows(&default);

    // The renders: the library's streak at every row the effect takes (and taps 0, a pass of one
    // tap); a row outside the effect's ranges would be refused.
    let scene = render::scene(root)?;
    let library = render::study_library(root)?;
    let pack = render::scene_pack(root, &scene, "reflections")?;
    let mut streaks: Vec<Streak> = rows.iter().map(|r| r.streak).collect();
    streaks.push(Streak { taps: 0, ..default });
    let taken: Vec<Streak> = streaks.iter().copied().filter(|s| render::accepts(&effect, s)).collect();
    let variants = [Variant { scene: &scene, pack: &pack, effect: EFFECT }];
    let timed = render::streak_costs(device, root, &variants, &taken, SWEEPS, FRAMES, SIZE)?.pop().unwrap_or_default();
    let mut timed = timed.into_iter();
    let costs: Vec<Option<StreakCost>> =
        streaks.iter().map(|s| if render::accepts(&effect, s) { timed.next().flatten() } else { None }).collect();
    write_streak_section(md, out, command, device, &effect, &default, &rows, &costs)?;

    // Half size against full size.
    let full_streak = Streak { sigma: 2.0 * default.sigma, taps: default.taps, spacing: 2.0 * default.spacing };
    let full_scene = render::with_params(
        render::variant_scene(&scene, &library, FULL_EFFECT),
        FULL_EFFECT,
        &render::streak_params(&full_streak),
    );
    let full_pack = render::scene_pack(root, &full_scene, "reflections-full")?;
    let half = render::render(device, root, &scene, &pack, FRAMES, SIZE)?;
    let full = render::render(device, root, &full_scene, &full_pack, FRAMES, SIZE)?;
    let none = render::render(device, root, &render::without(scene.clone(), EFFECT), &pack, FRAMES, SIZE)?;
    let full_effect = {
        let path = library.join(format!("{FULL_EFFECT}.effect.toml"));
        load_effects(&[(path.clone(), path.display().to_string())]).map_err(ReportError::Shader)?.remove(0)
    };
    let renders = Renders { half: &half, full: &full, none: &none, effect: &effect, full_effect: &full_effect };
    let cpu = resample_rows(&default);
    write_resample_section(md, command, &default, &full_streak, &renders, &cpu);
    Ok(())
}

fn rule_name(rule: SpacingRule, default: &Streak) -> String {
    match rule {
        SpacingRule::Default => format!("{} (default)", default.spacing),
        SpacingRule::Covering => format!("{REACH}σ / taps"),
    }
}

#[allow(clippy::too_many_arguments)]
fn write_streak_section(
    md: &mut String,
    out: &Path,
    command: &str,
    device: &Device,
    effect: &Effect,
    default: &Streak,
    rows: &[StreakRow],
    costs: &[Option<StreakCost>],
) -> Result<(), ReportError> {
    let sigma = default.sigma;
    let spacing_range = effect.param("spacing").and_then(|p| p.range);
    // A GPU cell: the effect refuses the setting, or its time (– without timestamps).
    let cell = |i: usize, of: fn(&StreakCost) -> f64| {
        let streak = rows.get(i).map_or(Streak { taps: 0, ..*default }, |r| r.streak);
        if render::accepts(effect, &streak) {
            optional_time(costs[i].as_ref().map(of))
        } else {
            "refused".to_owned()
        }
    };
    let nominal = 2.0 * sigma * sigma;
    let max_formula_gap = rows
        .iter()
        .map(|r| {
            let v = 2.0 * r.streak.variance();
            (v - r.error.variance).abs() / r.error.variance
        })
        .fold(0.0, f64::max);
    let [w, h] = SIZE;
    let _ = writeln!(md, "## Reflections: the streak against the Gaussian of the same variance\n");
    let _ = writeln!(
        md,
        "The reflections effect (`materials/reflections/`, issue 10) streaks its half-size buffer with two passes of \
         `streak_blur`, each `2·taps + 1` bilinear taps `spacing` texels apart along the buffer's columns, weighted \
         by a Gaussian of `sigma` texels and divided by the weights' sum. Mirrored on the CPU in f64 tap for tap \
         (`studies/src/reflections/streak.rs`: a tap at a fractional offset is the linear mix of the two texels \
         around it), the two passes are one kernel on whole texels, a pass's kernel convolved with itself. Its \
         variance is twice a pass's, Σ w_i ((i·s)² + f_i (1 − f_i)) / Σ w_i, f_i the fractional part of the offset \
         i·s (a bilinear tap adds f (1 − f) to the square of its offset); the kernel's own second moment agrees with \
         it to {} at every row. The artist asks for 2σ² = {nominal:.0} texels² (σ = {sigma}, the effect's default). \
         Against the continuous Gaussian of the **same** variance, sampled at the texel centres: the impulse \
         response's (unit mass) largest difference over the Gaussian's peak, and the RMS of the difference over the \
         Gaussian's RMS (over every texel where either is non-zero); the step's 10–90 % width read off the texel grid \
         (linear between texel centres) against the Gaussian's 2 · 1.2816 · √variance; *bright rows*, one and three \
         texels tall, covered by area, at eight phases an eighth of a texel apart: the largest difference from the \
         exact blur of the continuous bar over that blur's peak, and the *flicker*, how much the brightest texel \
         changes from phase to phase, (max − min) / max (the exact blur's does not change). The taps at the \
         effect's default spacing of {} texels, and at spacing = {REACH}σ / taps, which spreads them over ±{REACH}σ. \
         GPU: the reflection scene (`scenes/toyshop/reflections.toml`) rendered by the runtime on **{}** at {w}×{h} \
         (the buffer {}×{}), {FRAMES} frames, `taps` and `spacing` set on its `[effects.reflections]`; each pass's \
         median over the frames of its timestamps, the smaller of {SWEEPS} sweeps over the settings, *per pass* the \
         mean of the two passes; *refused*, a setting outside the effect's ranges{}, which the runtime does not \
         render. Not modelled on the CPU: the 10-10-10-2 rounding between and after the passes, the clamp at the \
         buffer's edges. Reproduce: `{command}`.\n",
        sci(max_formula_gap),
        default.spacing,
        device.info().name,
        w / 2,
        h / 2,
        spacing_range.map_or(String::new(), |(lo, hi)| format!(" (`spacing` within [{lo}, {hi}])")),
    );
    let _ = writeln!(
        md,
        "| spacing | taps | texels apart | reach (σ) | std (texels) | variance / 2σ² | impulse max \\|Δ\\| / peak | \
         impulse RMS | 10–90 % width (texels) | width error | bright rows max \\|Δ\\| | flicker | GPU ms / pass | \
         GPU ms / frame |"
    );
    let _ = writeln!(md, "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    for (i, r) in rows.iter().enumerate() {
        let e = &r.error;
        let _ = writeln!(
            md,
            "| {} | {} | {:.2} | {:.2} | {:.2} | {:.3} | {} | {} | {:.1} | {:+.1}% | {} | {} | {} | {} |",
            rule_name(r.rule, default),
            r.streak.taps,
            r.streak.spacing,
            r.streak.reach(),
            e.variance.sqrt(),
            e.variance / nominal,
            sci(e.impulse_max),
            sci(e.impulse_rms),
            e.step_width,
            100.0 * e.step_width_error,
            sci(e.rows_max),
            sci(e.rows_flicker),
            cell(i, StreakCost::per_pass),
            cell(i, StreakCost::per_frame),
        );
    }
    let copy = rows.len();
    let _ = writeln!(
        md,
        "| (one tap: a copy) | 0 | – | 0 | 0 | 0 | – | – | – | – | – | – | {} | {} |\n",
        cell(copy, StreakCost::per_pass),
        cell(copy, StreakCost::per_frame),
    );

    // The plot: the impulse RMS against the GPU ms a frame.
    let series_of = |rule: SpacingRule, cost: &[Option<StreakCost>], name: String| Series {
        name,
        points: rows
            .iter()
            .zip(cost)
            .filter(|(r, _)| r.rule == rule)
            .filter_map(|(r, c)| c.map(|c| (c.per_frame(), r.error.impulse_rms)))
            .collect(),
    };
    let series = vec![
        series_of(SpacingRule::Default, costs, format!("spacing {} (default)", default.spacing)),
        series_of(SpacingRule::Covering, costs, format!("spacing {REACH}σ/taps (the rows the effect takes)")),
    ];
    let timed = series.iter().any(|s| !s.points.is_empty());
    if timed {
        let path = out.join("accuracy-reflections-streak.png");
        let (xd, yd) = write_log_log(&path, &series).map_err(io(&path))?;
        let _ = writeln!(md, "![streak error against GPU ms](accuracy-reflections-streak.png)\n");
        let _ = writeln!(
            md,
            "*The impulse response's RMS difference from the Gaussian of the same variance against the GPU ms of the \
             two passes a frame, one point per taps ({} to {}), log-log: x from 1e{} to 1e{} ms, y from 1e{} to 1e{}, \
             a grey line per decade. Series: {}. Reproduce: `{command}`.*\n",
            TAPS[0],
            TAPS[TAPS.len() - 1],
            xd.0,
            xd.1,
            yd.0,
            yd.1,
            legend(&series)
        );
    } else {
        let _ = writeln!(md, "The device has no timestamps: the GPU columns are empty and there is no plot.\n");
    }

    // Reading it, from the numbers.
    let find = |rule: SpacingRule, taps: u32| rows.iter().position(|r| r.rule == rule && r.streak.taps == taps);
    let timed = |i: Option<usize>| i.and_then(|i| costs[i].map(|c| (&rows[i], c)));
    let d_at = find(SpacingRule::Default, default.taps);
    let d = d_at.map(|i| &rows[i]);
    // Half the default taps at the default spacing: what the taps buy.
    let fewer_at = find(SpacingRule::Default, default.taps / 2).filter(|_| default.taps > 1);
    let best_default = find(SpacingRule::Default, TAPS[TAPS.len() - 1]).map(|i| &rows[i]);
    let cover_few = find(SpacingRule::Covering, TAPS[0]).map(|i| &rows[i]);
    let cover_most = find(SpacingRule::Covering, TAPS[TAPS.len() - 1]).map(|i| &rows[i]);
    let mut reading = String::from("Reading it: ");
    if let Some(d) = d {
        let _ = write!(
            reading,
            "at its defaults (taps {}, spacing {}, σ = {sigma}) the streak reaches ±{:.2}σ, so the Gaussian is cut \
             where it is still {:.0}% of its peak: the artist gets {:.0}% of the variance asked for (a standard \
             deviation of {:.2} texels for the {:.2} of √2·σ, a 10–90 % edge of {:.1} texels for {:.1}), and its \
             shape, at the variance it has, is close to a Gaussian's ({} of the peak at most, {} RMS). ",
            d.streak.taps,
            d.streak.spacing,
            d.streak.reach(),
            100.0 * (-0.5 * d.streak.reach().powi(2)).exp(),
            100.0 * d.error.variance / nominal,
            d.error.variance.sqrt(),
            nominal.sqrt(),
            d.error.step_width,
            2.0 * super::streak::Z90 * nominal.sqrt(),
            sci(d.error.impulse_max),
            sci(d.error.impulse_rms)
        );
        if let Some(f) = fewer_at.map(|i| &rows[i]) {
            let _ = write!(
                reading,
                "`sigma` sets the streak's width only as far as the taps reach: at {} taps (±{:.2}σ) the same σ gives \
                 {:.0}% of 2σ², the weights' fall-off more than the width. ",
                f.streak.taps,
                f.streak.reach(),
                100.0 * f.error.variance / nominal
            );
        }
    }
    if let (Some(best), Some(few), Some(most)) = (best_default, cover_few, cover_most) {
        let covering = || rows.iter().filter(|r| r.rule == SpacingRule::Covering);
        let _ = write!(
            reading,
            "At the default spacing more taps widen the streak towards 2σ² ({:.0}% of it at {} taps) and keep its \
             shape error at {} RMS or less. Spreading the taps over ±{REACH}σ gets the variance right at any count \
             ({:.1}% to {:.1}% of 2σ²) but samples the Gaussian {:.1} to {:.1} texels apart, and the response is then \
             a comb of spikes unless the taps are close: RMS {} at {} taps, {} only at {} ({:.1} texels apart), and a \
             thin row moving by sub-texel steps flickers by up to {} of its brightness. A step's 10–90 % width is off \
             by only {:+.1}% at {} taps: an edge does not show the comb that a thin bright row does. ",
            100.0 * best.error.variance / nominal,
            best.streak.taps,
            sci(rows
                .iter()
                .filter(|r| r.rule == SpacingRule::Default)
                .map(|r| r.error.impulse_rms)
                .fold(0.0, f64::max)),
            100.0 * covering().map(|r| r.error.variance).fold(f64::MAX, f64::min) / nominal,
            100.0 * covering().map(|r| r.error.variance).fold(0.0, f64::max) / nominal,
            most.streak.spacing,
            few.streak.spacing,
            sci(few.error.impulse_rms),
            few.streak.taps,
            sci(most.error.impulse_rms),
            most.streak.taps,
            most.streak.spacing,
            sci(covering().map(|r| r.error.rows_flicker).fold(0.0, f64::max)),
            100.0 * few.error.step_width_error,
            few.streak.taps,
        );
        if let Some((_, hi)) = spacing_range {
            let taken: Vec<&StreakRow> = covering().filter(|r| render::accepts(effect, &r.streak)).collect();
            if taken.is_empty() {
                let _ =
                    write!(reading, "The effect refuses a spacing above {hi} texels: it takes none of these rows. ");
            } else {
                let _ = write!(
                    reading,
                    "The effect refuses a spacing above {hi} texels: of these rows it takes only those at {} taps, {} \
                     texels apart (RMS {}). ",
                    and_list(taken.iter().map(|r| r.streak.taps.to_string())),
                    and_list(taken.iter().map(|r| format!("{:.2}", r.streak.spacing))),
                    and_list(taken.iter().map(|r| sci(r.error.impulse_rms))),
                );
            }
        }
    }
    // The cost: a line through the rendered rows, against the taps.
    let timed_rows: Vec<(f64, f64)> =
        costs.iter().flatten().map(|c| (c.per_pass(), f64::from(c.streak.taps))).collect();
    if let Some((a, b)) = line_fit(&timed_rows) {
        let (lo, hi) = timed_rows.iter().fold((f64::MAX, 0.0f64), |(lo, hi), (m, _)| (lo.min(*m), hi.max(*m)));
        let off = timed_rows.iter().map(|(m, t)| (m - (a + b * t)).abs() / (a + b * t)).fold(0.0, f64::max);
        let _ = write!(
            reading,
            "On {} a pass costs {lo:.1} to {hi:.1} ms, about {a:.1} + {b:.2} × taps ms (a least-squares line through \
             the {} rendered rows, the one-tap copy included; every row within {:.0}% of it): the shader loops over \
             `−taps ..= taps`, so a texel takes 2·taps + 1 texture samples and the cost follows the taps, whatever \
             the spacing",
            device.info().name,
            timed_rows.len(),
            100.0 * off
        );
        match (timed(d_at), timed(find(SpacingRule::Covering, default.taps))) {
            (Some((d, dc)), Some((c, cc))) => {
                let _ = write!(
                    reading,
                    " ({} taps: {:.1} ms a pass {} texels apart, {:.1} ms {:.2} apart). ",
                    d.streak.taps,
                    dc.per_pass(),
                    d.streak.spacing,
                    cc.per_pass(),
                    c.streak.spacing
                );
            }
            _ => reading.push_str(". "),
        }
        if let (Some((d, dc)), Some((f, fc))) = (timed(d_at), timed(fewer_at)) {
            let _ = write!(
                reading,
                "So the trade is the taps against the variance: the defaults' two passes cost {:.1} ms a frame for \
                 {:.0}% of 2σ² at {} RMS; {} taps would cost {:.1} ms ({:.0}% less) for {:.0}% at {} RMS. ",
                dc.per_frame(),
                100.0 * d.error.variance / nominal,
                sci(d.error.impulse_rms),
                f.streak.taps,
                fc.per_frame(),
                100.0 * (1.0 - fc.per_frame() / dc.per_frame()),
                100.0 * f.error.variance / nominal,
                sci(f.error.impulse_rms),
            );
        }
        if let (Some(d), Some((c, _))) = (d, timed(find(SpacingRule::Covering, default.taps))) {
            let _ = write!(
                reading,
                "At the same {} taps and cost, spacing them {:.2} texels apart ({REACH}σ / taps) keeps {:.0}% of 2σ² \
                 instead of {:.0}%, but at {} RMS and a flicker of {} against the default spacing's {} and {}. ",
                c.streak.taps,
                c.streak.spacing,
                100.0 * c.error.variance / nominal,
                100.0 * d.error.variance / nominal,
                sci(c.error.impulse_rms),
                sci(c.error.rows_flicker),
                sci(d.error.impulse_rms),
                sci(d.error.rows_flicker),
            );
        }
        if default.taps >= super::streak::MAX_TAPS {
            let _ = write!(
                reading,
                "The defaults take the most taps the shader does (`REFLECTION_MAX_TAPS`, {}): more of 2σ² at σ = \
                 {sigma} needs a wider spacing, towards the comb. ",
                super::streak::MAX_TAPS
            );
        }
    }
    // The two passes of a row do the same work, and the sweeps the same renders: how far apart
    // they are is the timing noise.
    if !timed_rows.is_empty() {
        let pass_noise =
            costs.iter().flatten().map(|c| (c.first_ms - c.second_ms).abs() / c.per_pass()).fold(0.0, f64::max);
        let sweep_noise = costs.iter().flatten().map(|c| c.spread).fold(0.0, f64::max);
        let _ = write!(
            reading,
            "The two passes of a row do the same work, yet their times differ by up to {:.0}% of their mean, and a \
             setting's median in one sweep was up to {:.0}% above its median in the other: the timing noise of a \
             CPU device on a machine doing other work, to be read into every GPU column. ",
            100.0 * pass_noise,
            100.0 * sweep_noise
        );
    }
    reading.push_str(
        "The bright rows' largest error follows the impulse's at every row (the rows are thin); their flicker is \
         what moving them by sub-texel steps adds. ",
    );
    let _ = writeln!(
        md,
        "{reading}Not shown: the 10-10-10-2 rounding of the buffer between the passes (a quantisation of 1/1023 of the \
         range per pass) and the streak's cost on other devices (the line above is this one's).\n"
    );
    Ok(())
}

/// `a`, `a and b`, `a, b and c`.
fn and_list(items: impl Iterator<Item = String>) -> String {
    let items: Vec<String> = items.collect();
    match items.split_last() {
        None => String::new(),
        Some((last, [])) => last.clone(),
        Some((last, rest)) => format!("{} and {last}", rest.join(", ")),
    }
}

/// The least-squares line `ms = a + b · taps` through `(ms, taps)` points.
fn line_fit(points: &[(f64, f64)]) -> Option<(f64, f64)> {
    let n = points.len() as f64;
    if points.len() < 2 {
        return None;
    }
    let (sx, sy) = points.iter().fold((0.0, 0.0), |(sx, sy), (y, x)| (sx + x, sy + y));
    let (mx, my) = (sx / n, sy / n);
    let sxx: f64 = points.iter().map(|(_, x)| (x - mx).powi(2)).sum();
    let sxy: f64 = points.iter().map(|(y, x)| (x - mx) * (y - my)).sum();
    (sxx > 0.0).then(|| (my - sxy / sxx * mx, sxy / sxx))
}

fn pct(v: f64) -> String {
    if (100.0 * v).abs() < 0.05 {
        "0.0%".to_owned()
    } else {
        format!("{:+.1}%", 100.0 * v)
    }
}

struct Renders<'a> {
    half: &'a RenderOutput,
    full: &'a RenderOutput,
    none: &'a RenderOutput,
    effect: &'a Effect,
    full_effect: &'a Effect,
}

/// The GPU ms a frame of `effect`'s three passes: the sum of their medians.
fn effect_ms(o: &RenderOutput, effect: &str) -> Option<f64> {
    ["proxies", STREAK_PASSES[0], STREAK_PASSES[1]].iter().map(|p| render::pass_ms(o, effect, p)).sum()
}

fn effect_bytes(effect: &Effect, output: [u32; 2]) -> u64 {
    effect.targets.iter().map(|t| t.bytes(output)).sum()
}

fn write_resample_section(
    md: &mut String,
    command: &str,
    default: &Streak,
    full_streak: &Streak,
    r: &Renders,
    cpu: &[(String, ResampleError, ResampleError)],
) {
    let [w, h] = SIZE;
    let _ = writeln!(md, "## Reflections: the half-size buffer against full size\n");
    let _ = writeln!(
        md,
        "The effect draws its reflectors into a half-size buffer (the chapter's choice, for memory and fill rate) and \
         the wet street reads it back through the bilinear filter at its own pixels. Held here against a full-size \
         buffer in two ways. **Rendered**: the reflection scene rendered by the runtime at {w}×{h}, {FRAMES} frames, \
         with the library's effect and with `{FULL_EFFECT}`, a copy of its effect file whose targets are `size = \
         \"output\"` and whose `spacing` may be twice as large, its texels being half as tall (written by the study into `target/downpour/reflections-study/effects/` and added to the scene's \
         `library`; the scene turns it on instead of the library's effect, since two effects may not declare one \
         target), streaking with σ = {}, spacing {} full-size texels and the same {} taps: the half-size kernel on \
         the screen, so the two differ by the buffer's resolution alone. The last frames compared: FLIP (LDR, the \
         display's bytes, the `nv-flip` crate, its default 67 pixels per degree) averaged over the *reflected* \
         pixels, those where either frame differs from the frame without the effect by more than one step of a byte, \
         and the mean and largest difference of a channel there in linear units (the display's sRGB decoded, after \
         the tone map). This is the street as it is seen, the ripples' warp and the tone map included; it measures \
         this scene's reflectors only. **CPU** (`studies/src/reflections/resample.rs`): sharp reflector shapes drawn \
         analytically into a {}×{} buffer (texels covered by area), streaked at full size, against the same shapes \
         brought to half size, streaked with the effect's σ = {}, spacing {}, taps {}, and read back at every \
         full-size pixel through the bilinear filter; half size two ways: *box*, the 2×2 mean (an antialiased \
         half-size render), and *point*, the shapes sampled at the half-size texel centres (what the reflection \
         pass's rasteriser does without multisampling). The largest difference and the RMS over the pixels where \
         either exceeds 1% of the peak, in units of the full-size result's peak, and the change of the total \
         radiance (*energy*); no warp, no rounding, no tone map. Both, because they answer two questions: the \
         render is the effect as it is seen, but through few reflectors blurred by the ripples; the shapes isolate \
         the resampling, include reflectors thinner than a half-size texel, and are what the tests hold to a bound \
         (`studies/tests/reflections.rs`). Reproduce: `{command}`.\n",
        full_streak.sigma,
        full_streak.spacing,
        full_streak.taps,
        resample::WIDTH,
        resample::HEIGHT,
        default.sigma,
        default.spacing,
        default.taps,
    );

    // Cost and memory of each buffer.
    let pass = |o: &RenderOutput, effect: &str, name: &str| render::pass_ms(o, effect, name);
    let _ = writeln!(
        md,
        "| buffer | size at {w}×{h} | device bytes at {w}×{h} | at {}×{} | GPU ms: proxies | {} | {} | the three a frame |",
        HD[0], HD[1], STREAK_PASSES[0], STREAK_PASSES[1]
    );
    let _ = writeln!(md, "|---|---|---:|---:|---:|---:|---:|---:|");
    for (label, o, name, effect, div) in [
        ("half (the effect)", r.half, EFFECT, r.effect, 2),
        ("full (`reflections_full`)", r.full, FULL_EFFECT, r.full_effect, 1),
    ] {
        let report = o.report.effects.iter().find(|e| e.name == name);
        let bytes = report.map_or(effect_bytes(effect, SIZE), |e| e.bytes);
        let _ = writeln!(
            md,
            "| {label} | {}×{} | {} | {} | {} | {} | {} | {} |",
            w / div,
            h / div,
            mib(bytes),
            mib(effect_bytes(effect, HD)),
            optional_time(pass(o, name, "proxies")),
            optional_time(pass(o, name, STREAK_PASSES[0])),
            optional_time(pass(o, name, STREAK_PASSES[1])),
            optional_time(effect_ms(o, name)),
        );
    }
    let (half, full, none) = (r.half.frames.last(), r.full.frames.last(), r.none.frames.last());
    let compared = match (half, full, none) {
        (Some(half), Some(full), Some(none)) => {
            let mask = render::reflected_pixels(none, &[half, full]);
            Some((render::compare(full, half, &mask), render::compare(full, none, &mask)))
        }
        _ => None,
    };
    if let Some((halved, unreflected)) = compared {
        let _ = writeln!(
            md,
            "\nThe frames, against the full-size buffer's, over its {} reflected pixels ({:.1}% of the frame):\n",
            halved.pixels,
            100.0 * halved.pixels as f64 / f64::from(w * h)
        );
        let _ = writeln!(md, "| frame | FLIP mean | mean \\|Δ\\| (linear) | max \\|Δ\\| (linear) |");
        let _ = writeln!(md, "|---|---:|---:|---:|");
        for (label, d) in
            [("half-size buffer (the effect)", &halved), ("no reflections (the scale of the effect)", &unreflected)]
        {
            let _ = writeln!(md, "| {label} | {:.4} | {} | {} |", d.flip_mean, sci(d.mean_abs), sci(d.max_abs));
        }
        let _ = writeln!(md);
    }
    let _ = writeln!(md, "The CPU shapes, half size against full size:\n");
    let _ = writeln!(
        md,
        "| reflector | full-size peak | box: max \\|Δ\\| | box: RMS | box: energy | point: max \\|Δ\\| | point: RMS | point: energy |"
    );
    let _ = writeln!(md, "|---|---:|---:|---:|---:|---:|---:|---:|");
    for (name, b, p) in cpu {
        let _ = writeln!(
            md,
            "| {name} | {:.3} | {} | {} | {} | {} | {} | {} |",
            b.peak,
            sci(b.max),
            sci(b.rms),
            pct(b.energy),
            sci(p.max),
            sci(p.rms),
            pct(p.energy)
        );
    }

    let mut reading = String::from("\nReading it: ");
    let (hb, fb) = (effect_bytes(r.effect, HD), effect_bytes(r.full_effect, HD));
    let _ = write!(
        reading,
        "the full-size buffer takes {:.0}× the memory ({} against {} at {}×{}: two 10-10-10-2 colour targets and a \
         32-bit depth) ",
        fb as f64 / hb as f64,
        mib(fb),
        mib(hb),
        HD[0],
        HD[1]
    );
    let total = effect_ms;
    let streak = |o: &RenderOutput, name: &str| STREAK_PASSES.iter().map(|p| render::pass_ms(o, name, p)).sum();
    let streaks: (Option<f64>, Option<f64>) = (streak(r.half, EFFECT), streak(r.full, FULL_EFFECT));
    match (total(r.half, EFFECT), total(r.full, FULL_EFFECT), streaks) {
        (Some(a), Some(b), (Some(sa), Some(sb))) if a > 0.0 && b > 0.0 => {
            let _ = write!(
                reading,
                "and {:.1}× the GPU time ({b:.1} against {a:.1} ms a frame here; the streak's two passes are {:.0}% \
                 and {:.0}% of it). ",
                b / a,
                100.0 * sb / b,
                100.0 * sa / a
            );
        }
        _ => reading.push_str("(no timestamps on this device). "),
    }
    if let Some((halved, unreflected)) = compared {
        let _ = write!(
            reading,
            "In the rendered street the half-size buffer's frame is {:.1}% of the reflections' own contribution away \
             from the full-size one's (mean linear |Δ| {} against {} between the frames with and without \
             reflections; FLIP {:.4} against {:.4}), with a largest difference of {} at a pixel: at this scene's \
             reflectors, seen through the ripples and the tone map, the half size costs little. ",
            100.0 * halved.mean_abs / unreflected.mean_abs.max(1e-12),
            sci(halved.mean_abs),
            sci(unreflected.mean_abs),
            halved.flip_mean,
            unreflected.flip_mean,
            sci(halved.max_abs)
        );
    }
    if let Some((_, b, p)) = cpu.last() {
        let thin = cpu.iter().filter(|(n, _, _)| n.contains("post") || n.contains("far bulb"));
        let worst_thin = thin.fold(0.0f64, |m, (_, b, p)| m.max(b.rms).max(p.rms));
        let _ = write!(
            reading,
            "On the CPU, where nothing hides it, the error is at the horizontal edges: the streak is vertical only, so \
             across the screen the half-size buffer is never blurred, and a bilinear read of a half-size edge is two \
             full-size pixels wide; over all the shapes the RMS is {} of the peak ({} point-sampled), the largest \
             difference {} ({}), at the window's vertical edges and the thin shapes. What is narrower than two pixels \
             loses its own peak: the 1.2-pixel post and the far bulb are off by up to {} RMS of theirs, and point \
             sampling, which is what the reflection pass does, also changes their energy (it draws a thin shape in a \
             whole half-size texel or not at all: a thin post flickers as it moves across the texels). The box rows \
             keep the energy: the 2×2 mean and the bilinear read are both normalised. ",
            sci(b.rms),
            sci(p.rms),
            sci(b.max),
            sci(p.max),
            sci(worst_thin)
        );
    }
    let _ = writeln!(
        md,
        "{reading}Not shown: other scenes' reflectors (thin bright lines seen edge-on, the taxi's lights), other \
         output sizes, MSAA in the reflection pass, and a full-size buffer's better-sampled streak (the full-size \
         copy keeps the half-size kernel's taps, spaced twice as far in its texels).\n"
    );
}
