//! The `[water]` table of a scene file: the puddle ripple simulation's settings (integrator,
//! lattice size and spacing, wave speed, damping, Jacobi sweeps and tolerance, raindrops). Every key is
//! typed and range-checked here; whether the settings are *stable* at the scene's frame rate
//! is the runtime's stability planner's call, made before the first frame.

use super::{Cx, Value};
use crate::parse::closest;
use crate::scene::{Integrator, Water};

const WATER_KEYS: [&str; 10] = [
    "integrator",
    "size",
    "spacing",
    "wave_speed",
    "damping",
    "jacobi_sweeps",
    "jacobi_tolerance",
    "allow_euler",
    "drops_per_second",
    "drop_mass",
];

impl Cx {
    pub(super) fn water(&mut self, value: &Value) -> Option<Water> {
        let table = self.table(value, "water")?;
        let mut w = Water { span: value.span(), ..Water::default() };
        let mut ok = true;
        for (key, value) in table.iter() {
            let good = match key.get_ref().as_ref() {
                "integrator" => self.integrator(value).map(|i| w.integrator = i).is_some(),
                "size" => self.integer(value, "water.size", 2, 4096).map(|n| w.size = n).is_some(),
                "spacing" => self.ranged(value, "water.spacing", 0.0, 1000.0, true).map(|x| w.spacing = x).is_some(),
                "wave_speed" => {
                    self.ranged(value, "water.wave_speed", 0.0, 1000.0, false).map(|x| w.wave_speed = x).is_some()
                }
                "damping" => self.ranged(value, "water.damping", 0.0, 1000.0, false).map(|x| w.damping = x).is_some(),
                "jacobi_sweeps" => {
                    self.integer(value, "water.jacobi_sweeps", 1, 1024).map(|n| w.jacobi_sweeps = n).is_some()
                }
                "jacobi_tolerance" => self
                    .ranged(value, "water.jacobi_tolerance", 0.0, 0.5, true)
                    .map(|x| w.jacobi_tolerance = x)
                    .is_some(),
                "allow_euler" => self.boolean(value, "water.allow_euler").map(|b| w.allow_euler = b).is_some(),
                "drops_per_second" => self
                    .ranged(value, "water.drops_per_second", 0.0, 100_000.0, false)
                    .map(|x| w.drops_per_second = x)
                    .is_some(),
                // The seeding kernel clamps masses to ±1e4 (MAX_DROP_MASS in water_seed.toml).
                "drop_mass" => {
                    self.ranged(value, "water.drop_mass", 0.0, 1.0e4, false).map(|x| w.drop_mass = x).is_some()
                }
                other => {
                    self.unknown_key(key, other, "in [water]", &WATER_KEYS);
                    false
                }
            };
            ok &= good;
        }
        ok.then_some(w)
    }

    fn integrator(&mut self, value: &Value) -> Option<Integrator> {
        let name = self.string(value, "water.integrator")?;
        let found = Integrator::from_axis_value(&name);
        if found.is_none() {
            let names: Vec<&str> = Integrator::ALL.iter().map(|i| i.axis_value()).collect();
            let d = self.error(value.span(), format!("unknown integrator `{name}`"));
            d.label = Some("not an integrator of water_ripples".into());
            d.hint = Some(match closest(&name, &names) {
                Some(best) => format!("did you mean `{best}`? integrators: {}", names.join(", ")),
                None => format!("integrators: {}", names.join(", ")),
            });
        }
        found
    }
}
