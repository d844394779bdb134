//! Learning from real human demonstrations: the LASA handwriting shapes
//! (7 demonstrations each, drawn on a tablet, all ending at the origin).
//! fit -> reproduce -> retrieve must give a trajectory that looks like the
//! demonstrations: same start and end, similar length and path.

use adhsmm_tests::{mean_distance, repo_data, resample};
use csv_table::Table;
use duration::DurationKind;
use gauss::Gaussian;
use hsmm::{fit, reproduction_states, FitOptions, Recording};
use trajectory::Retriever;

/// dt of each shape, from the data's README.
const SHAPES: [(&str, f64); 5] = [
    ("Angle", 0.002968502735264841),
    ("CShape", 0.0038637225557244434),
    ("GShape", 0.00591251759479233),
    ("Sshape", 0.004622234108395177),
    ("WShape", 0.00465920237247465),
];

#[test]
fn reproductions_of_lasa_shapes_follow_the_demonstrations() {
    let root = repo_data().join("lasa");
    assert!(
        root.is_dir(),
        "the LASA data is expected at {} (data/ in the repository)",
        root.display()
    );
    for (shape, dt) in SHAPES {
        let tables: Vec<Table> = (0..7)
            .map(|n| Table::read(root.join(shape).join(format!("demo_{n}.csv"))).unwrap())
            .collect();
        let demos: Vec<Recording> = tables
            .iter()
            .map(|t| Recording::from_table(t, &[] as &[&str]).unwrap())
            .collect();
        let options = FitOptions::new(8, 2, dt).unwrap().with_seed(1);
        let fitted = fit::<Gaussian, DurationKind>(&demos, &options).unwrap();
        let model = &fitted.model;
        let rep = reproduction_states(model.hsmm(), None, None).unwrap();
        let traj = Retriever::new(model.emissions(), 2, dt)
            .unwrap()
            .retrieve(&rep.states, 1.0)
            .unwrap();
        let x: Vec<Vec<f64>> = traj.positions().chunks(2).map(<[f64]>::to_vec).collect();

        // Its length lies in (about) the range of the demonstrations' lengths.
        let n = x.len() as f64;
        assert!(
            (700.0..1300.0).contains(&n),
            "{shape}: {n} steps for demos of 1000"
        );

        // It starts where the demonstrations start and ends at the origin.
        let extent = tables[0]
            .rows
            .iter()
            .map(|r| (r[0] * r[0] + r[1] * r[1]).sqrt())
            .fold(0.0, f64::max);
        let mean_start: Vec<f64> = (0..2)
            .map(|d| tables.iter().map(|t| t.rows[0][d]).sum::<f64>() / 7.0)
            .collect();
        let start_gap = mean_distance(&[x[0].clone()], &[mean_start]);
        let end_gap = mean_distance(&[x[x.len() - 1].clone()], &[vec![0.0, 0.0]]);
        assert!(
            start_gap < 0.1 * extent,
            "{shape}: starts {start_gap:.1} mm off (extent {extent:.0} mm)"
        );
        assert!(
            end_gap < 0.05 * extent,
            "{shape}: ends {end_gap:.1} mm from the origin"
        );

        // Time-normalised, it stays close to the mean demonstration, closer
        // than the demonstrations' own spread allows a bad fit to be.
        let m = 200;
        let demos_r: Vec<Vec<Vec<f64>>> = tables.iter().map(|t| resample(&t.rows, m)).collect();
        let mean: Vec<Vec<f64>> = (0..m)
            .map(|k| {
                (0..2)
                    .map(|d| demos_r.iter().map(|r| r[k][d]).sum::<f64>() / 7.0)
                    .collect()
            })
            .collect();
        let gap = mean_distance(&resample(&x, m), &mean);
        let spread = demos_r
            .iter()
            .map(|r| mean_distance(r, &mean))
            .fold(0.0, f64::max);
        assert!(
            gap < (2.0 * spread).max(0.08 * extent),
            "{shape}: {gap:.1} mm from the mean demo (demos spread up to {spread:.1} mm, extent {extent:.0} mm)"
        );
        eprintln!("{shape}: {} steps, start {start_gap:.1} mm, end {end_gap:.1} mm, mean gap {gap:.1} mm (spread {spread:.1} mm)", x.len());
    }
}
