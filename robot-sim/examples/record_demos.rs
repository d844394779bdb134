//! Records the paper's demonstration sets as CSV files for `adhsmm fit`:
//! six pouring demonstrations (three almost empty, three full) and twelve
//! handover demonstrations (four per speed level).
//!
//! `cargo run -p adhsmm-robot-sim --example record_demos -- OUT_DIR`

use std::fs::File;
use std::io::BufWriter;

use gauss::Rng;
use robot_sim::{HandoverDemonstrator, PouringDemonstrator, SimError, Speed};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = std::env::args().nth(1).unwrap_or_else(|| "demos".into());
    std::fs::create_dir_all(&dir)?;
    let mut rng = Rng::new(2016);
    let save = |name: String, d: &robot_sim::Table| -> Result<(), SimError> {
        let f = File::create(format!("{dir}/{name}")).map_err(|e| SimError::Io {
            what: "demonstration file",
            message: e.to_string(),
        })?;
        d.write_to(BufWriter::new(f)).map_err(|e| SimError::Io {
            what: "demonstration file",
            message: e.to_string(),
        })
    };
    let pour = PouringDemonstrator::default();
    for (k, fill) in [0.15, 0.15, 0.15, 1.0, 1.0, 1.0].into_iter().enumerate() {
        let d = pour.record(fill, &mut rng)?;
        println!(
            "pour{k}: fill {fill:.2} u0 {:.2} N, {} rows, pour {:.2} s, poured {:.3} kg, left {:.3} kg",
            d.u0,
            d.demonstration.rows.len(),
            d.pour_time,
            d.poured,
            d.remaining
        );
        save(format!("pour{k}.csv"), &d.demonstration)?;
    }
    let hand = HandoverDemonstrator::default();
    for (k, speed) in Speed::ALL.iter().flat_map(|s| [*s; 4]).enumerate() {
        let d = hand.record(speed, &mut rng)?;
        println!(
            "handover{k}: {speed:?} reach {:.2} s, grasp at {:.2} s, {} rows",
            d.reach_duration,
            d.grasp_time,
            d.demonstration.rows.len()
        );
        save(format!("handover{k}.csv"), &d.demonstration)?;
    }
    Ok(())
}
