//! The README's main job: the paper's scene over a sweep of ⟨ε⟩ with burst
//! statistics.
//!
//! The simulator is not wired yet (issue "saltation: the facade simulator");
//! until it lands this example only says so.

fn main() {
    eprintln!(
        "saltation `bursts` example: the facade simulator has not landed yet.\n\
         Once it does, this runs the paper scene at θ/θc = 1.02 over a sweep of\n\
         the mean dissipation ⟨ε⟩ (0.005 → 0.06 kg m⁻¹ s⁻³) and prints the burst\n\
         statistics (number of bursts, mean waiting time, mean flux)."
    );
}
