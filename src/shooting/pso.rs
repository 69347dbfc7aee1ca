//! A seeded particle swarm over the unit box (global-best topology,
//! constriction coefficients of Clerc and Kennedy). Particles are evaluated
//! in parallel with rayon; every random number is drawn on one thread in a
//! fixed order, so a seed reproduces a run exactly whatever the core count.

use rand::{RngExt, SeedableRng};
use rayon::prelude::*;

/// Swarm settings.
#[derive(Debug, Clone, Copy)]
pub struct SwarmOptions {
    /// Particles.
    pub particles: usize,
    /// Iterations after the initial evaluation.
    pub iterations: usize,
    /// Random seed.
    pub seed: u64,
    /// Largest velocity per coordinate, as a fraction of the unit box.
    pub max_velocity: f64,
}

/// What the swarm found.
#[derive(Debug, Clone)]
pub struct SwarmResult {
    /// Best position (unit box).
    pub best: Vec<f64>,
    /// Its fitness.
    pub fitness: f64,
    /// Fitness evaluations.
    pub evaluations: usize,
}

/// Inertia and acceleration coefficients (constriction form, chi = 0.7298).
const INERTIA: f64 = 0.7298;
const PULL: f64 = 1.496_18;

/// Minimises `fitness` over `[0, 1]^n`. `seeds` are placed as the first
/// particles (clamped to the box); the rest start uniformly at random.
pub fn minimise<F>(n: usize, seeds: &[Vec<f64>], opts: &SwarmOptions, fitness: F) -> SwarmResult
where
    F: Fn(&[f64]) -> f64 + Sync,
{
    let mut rng = rand::rngs::StdRng::seed_from_u64(opts.seed);
    let np = opts.particles.max(seeds.len()).max(1);
    let mut pos: Vec<Vec<f64>> = (0..np)
        .map(|i| match seeds.get(i) {
            Some(s) => s.iter().map(|v| v.clamp(0.0, 1.0)).collect(),
            None => (0..n).map(|_| rng.random::<f64>()).collect(),
        })
        .collect();
    let vmax = opts.max_velocity;
    let mut vel: Vec<Vec<f64>> =
        (0..np).map(|_| (0..n).map(|_| vmax * (2.0 * rng.random::<f64>() - 1.0)).collect()).collect();
    let score = |p: &[Vec<f64>]| -> Vec<f64> {
        p.par_iter().map(|x| fitness(x)).map(|f| if f.is_nan() { f64::INFINITY } else { f }).collect()
    };
    let mut fit = score(&pos);
    let mut evaluations = np;
    let mut best_pos = pos.clone();
    let mut best_fit = fit.clone();
    let mut g = argmin(&best_fit);
    for _ in 0..opts.iterations {
        for i in 0..np {
            for d in 0..n {
                let (r1, r2): (f64, f64) = (rng.random(), rng.random());
                let v = INERTIA * vel[i][d]
                    + PULL * r1 * (best_pos[i][d] - pos[i][d])
                    + PULL * r2 * (best_pos[g][d] - pos[i][d]);
                vel[i][d] = v.clamp(-vmax, vmax);
                let x = pos[i][d] + vel[i][d];
                // Absorbing walls: stop at the bound, lose the velocity.
                if !(0.0..=1.0).contains(&x) {
                    vel[i][d] = 0.0;
                }
                pos[i][d] = x.clamp(0.0, 1.0);
            }
        }
        fit = score(&pos);
        evaluations += np;
        for i in 0..np {
            if fit[i] < best_fit[i] {
                best_fit[i] = fit[i];
                best_pos[i].clone_from(&pos[i]);
            }
        }
        g = argmin(&best_fit);
    }
    SwarmResult { best: best_pos[g].clone(), fitness: best_fit[g], evaluations }
}

fn argmin(v: &[f64]) -> usize {
    v.iter().enumerate().min_by(|a, b| a.1.total_cmp(b.1)).map_or(0, |(i, _)| i)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rosenbrock(y: &[f64]) -> f64 {
        // x = 4 y - 2: the minimum x = (1, 1) is y = (0.75, 0.75).
        let x: Vec<f64> = y.iter().map(|v| 4.0 * v - 2.0).collect();
        (x[0] - 1.0).powi(2) + 100.0 * (x[1] - x[0] * x[0]).powi(2)
    }

    #[test]
    fn finds_the_rosenbrock_valley_floor_and_repeats_with_its_seed() {
        let opts = SwarmOptions { particles: 30, iterations: 200, seed: 7, max_velocity: 0.2 };
        let a = minimise(2, &[], &opts, rosenbrock);
        let b = minimise(2, &[], &opts, rosenbrock);
        assert!(a.fitness < 1e-4, "fitness {}", a.fitness);
        assert_eq!(a.best, b.best);
        assert_eq!(a.evaluations, 30 * 201);
        let c = minimise(2, &[], &SwarmOptions { seed: 8, ..opts }, rosenbrock);
        assert_ne!(a.best, c.best);
    }

    #[test]
    fn a_seed_particle_that_is_optimal_is_kept() {
        let opts = SwarmOptions { particles: 5, iterations: 3, seed: 1, max_velocity: 0.2 };
        let r = minimise(2, &[vec![0.75, 0.75]], &opts, |y| (y[0] - 0.75).powi(2) + (y[1] - 0.75).powi(2));
        assert_eq!(r.fitness, 0.0);
    }
}
