//! The examples' pipelines, run as the `examples/` targets run them, with
//! what each one shows checked.
use adhsmm_examples::arm::{distance, START};
use adhsmm_examples::{hmm, online_loop, user_model};
use duration::Geometric;
use hsmm::End;
use model_file::ModelFile;

#[test]
fn a_user_student_t_and_duration_table_drive_the_arm_to_the_goal() {
    let run = user_model::run(7).unwrap();
    assert_eq!(
        run.end,
        End::Final {
            state: user_model::STATES - 1
        }
    );
    let goal = &user_model::teacher().via[2];
    let (first, last) = (run.locations[0], run.locations[user_model::STATES - 1]);
    assert!(
        (first[0] - START[5]).abs() < 0.02 && (first[1] - START[6]).abs() < 0.02,
        "{run}"
    );
    assert!(
        (last[0] - goal[0]).abs() < 0.02 && (last[1] - goal[1]).abs() < 0.02,
        "{run}"
    );
    // About as long as a demonstration (the last state is held its median).
    let longest = run.demo_steps.iter().max().copied().unwrap();
    assert!(run.steps > longest / 2 && run.steps < 2 * longest, "{run}");
    let t = run.tracking;
    assert_eq!(t.steps, run.steps);
    assert!(t.rms < 0.01 && t.final_error < 0.01, "{run}");
    assert_eq!(t.saturated_steps, 0, "{run}");
}

#[test]
fn the_student_t_model_is_learnt_by_the_semi_markov_em() {
    use adhsmm_examples::{DurationTable, StudentT};
    let mut rng = gauss::Rng::new(7);
    let teacher = user_model::teacher();
    let demos: Vec<_> = (0..5).map(|_| teacher.record(&mut rng).unwrap()).collect();
    // One start, the HMM initialisation: the EM's history begins at its
    // objective and rises (each emission step kept only where it raises its
    // part: the Student-t's moment matching is not the maximum).
    let one = hsmm::FitOptions::new(user_model::STATES, 2, user_model::DT)
        .unwrap()
        .with_semi_markov(1, 100, 1e-6)
        .unwrap();
    let from_hmm = hsmm::fit::<StudentT, DurationTable>(&demos, &one).unwrap();
    let h = &from_hmm.history;
    assert!(h.len() > 1 && h[h.len() - 1] > h[0], "{h:?}");
    assert!(
        h.windows(2).all(|w| w[1] >= w[0] - 1e-9 * w[0].abs()),
        "{h:?}"
    );
    // The default seeded starts climb well past it.
    let options = hsmm::FitOptions::new(user_model::STATES, 2, user_model::DT).unwrap();
    let fitted = hsmm::fit::<StudentT, DurationTable>(&demos, &options).unwrap();
    assert!(fitted.report.objective_value > h[0] + 10.0, "{fitted}");
    assert_eq!(Some(&fitted.report.objective_value), fitted.history.last());
}

#[test]
fn the_hmm_goes_through_its_model_file_and_drives_the_tool_to_the_goal() {
    let path =
        std::env::temp_dir().join(format!("adhsmm-examples-hmm-{}.json", std::process::id()));
    let run = hmm::run(7, Some(&path)).unwrap();
    let saved = ModelFile::<Geometric>::load(&path);
    std::fs::remove_file(&path).unwrap();
    assert!(run.round_trip, "{run}");
    assert_eq!(saved.unwrap().to_json().len(), run.file_bytes);
    assert_eq!(
        run.end,
        End::Final {
            state: hmm::STATES - 1
        }
    );
    for (stay, median) in &run.stay {
        assert!((0.5..1.0).contains(stay) && *median >= 1, "{run}");
    }
    let t = run.tracking;
    assert!(t.rms < 5e-3 && t.final_error < 5e-3, "{run}");
    // The reference ends at the demonstrations' goal.
    assert!(distance(&run.reference_end, &run.goal) < 5e-3, "{run}");
}

#[test]
fn the_user_model_drives_the_arm_online_through_every_state_to_the_natural_end() {
    let run = online_loop::run(7).unwrap();
    let longest = run.demo_steps.iter().max().copied().unwrap();
    assert!(run.steps > longest / 2 && run.steps < 2 * longest, "{run}");
    // A left-right model: every state in order, none skipped, none revisited.
    let mut order = run.states.clone();
    order.dedup();
    assert_eq!(order, (0..user_model::STATES).collect::<Vec<_>>(), "{run}");
    assert_eq!(run.vanished_steps, 0, "{run}");
    assert!(run.final_error < 0.01, "{run}");
}
