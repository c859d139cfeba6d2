//! Running statistics that normalise observations and scale rewards.

/// Running mean and variance (Chan et al.'s parallel update), for observation and
/// return normalisation.
#[derive(Clone, Debug, PartialEq)]
pub struct RunningMeanStd {
    pub mean: Vec<f64>,
    pub var: Vec<f64>,
    pub count: f64,
}

impl RunningMeanStd {
    pub fn new(dim: usize) -> Self {
        RunningMeanStd {
            mean: vec![0.0; dim],
            var: vec![1.0; dim],
            count: 1e-4,
        }
    }

    /// Adds a batch of rows (`data.len()` a multiple of the dimension).
    pub fn update(&mut self, data: &[f32]) {
        let dim = self.mean.len();
        let n = data.len() / dim;
        if n == 0 {
            return;
        }
        let mut mean = vec![0.0; dim];
        let mut var = vec![0.0; dim];
        for row in data.chunks_exact(dim) {
            for (m, &x) in mean.iter_mut().zip(row) {
                *m += x as f64;
            }
        }
        mean.iter_mut().for_each(|m| *m /= n as f64);
        for row in data.chunks_exact(dim) {
            for k in 0..dim {
                let d = row[k] as f64 - mean[k];
                var[k] += d * d;
            }
        }
        var.iter_mut().for_each(|v| *v /= n as f64);
        let total = self.count + n as f64;
        for k in 0..dim {
            let delta = mean[k] - self.mean[k];
            let m2 = self.var[k] * self.count
                + var[k] * n as f64
                + delta * delta * self.count * n as f64 / total;
            self.mean[k] += delta * n as f64 / total;
            self.var[k] = m2 / total;
        }
        self.count = total;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn batched_updates_match_the_whole_data_moments() {
        let data: Vec<f32> = (0..3000)
            .map(|i| ((i * 7919) % 1000) as f32 / 100.0)
            .collect();
        let mut r = RunningMeanStd::new(3);
        for chunk in data.chunks(3 * 50) {
            r.update(chunk);
        }
        for k in 0..3 {
            let col: Vec<f64> = data.iter().skip(k).step_by(3).map(|&x| x as f64).collect();
            let m = col.iter().sum::<f64>() / col.len() as f64;
            let v = col.iter().map(|x| (x - m).powi(2)).sum::<f64>() / col.len() as f64;
            assert!((r.mean[k] - m).abs() < 1e-3, "{} {m}", r.mean[k]);
            assert!((r.var[k] - v).abs() / v < 1e-3, "{} {v}", r.var[k]);
        }
    }
}
