//! Same seed, same bits.

use nn::{Mlp, Trainer};

use crate::{bits, uniform};

const SIZES: [usize; 4] = [10, 256, 256, 2];

fn train(seed: u64, steps: usize) -> Mlp {
    let n = 64;
    let x = uniform(n * 10, -1.0, 1.0, 11);
    let y = uniform(n * 2, -1.0, 1.0, 12);
    let mut trainer = Trainer::new(Mlp::new(&SIZES, seed), n);
    for s in 0..steps {
        // A decaying learning rate, as the chapter's cosine schedule passes one.
        trainer.step(&x, &y, 1e-3 / (1 + s) as f32);
    }
    trainer.into_mlp()
}

#[test]
fn same_seed_gives_identical_initial_weights() {
    assert_eq!(bits(&Mlp::new(&SIZES, 7)), bits(&Mlp::new(&SIZES, 7)));
    assert_ne!(bits(&Mlp::new(&SIZES, 7)), bits(&Mlp::new(&SIZES, 8)));
}

#[test]
fn initial_weights_are_pinned() {
    // Pcg64 and rand 0.8's f32 uniform are portable, so these values are the
    // same on every machine. A change here changes every trained policy.
    let mlp = Mlp::new(&[2, 2, 1], 0);
    // w0 (2×2), b0, w1 (1×2), b1 ≈ [0.46893162, -0.4654327, -0.6354448,
    // 0.26571852], [0.40077084, -0.5400083], [-0.2310121, 0.30532295], [-0.54336476]
    let pinned: [u32; 9] = [
        1055922126, 3203288370, 3206720643, 1049103426, 1053635030, 3205119484, 3194785392,
        1050432330, 3205175796,
    ];
    let got: Vec<u32> = bits(&mlp).concat();
    assert_eq!(got, pinned, "as floats: {:?}", mlp.params());
}

#[test]
fn same_seed_gives_identical_training() {
    assert_eq!(bits(&train(0, 20)), bits(&train(0, 20)));
}

#[test]
fn training_on_another_thread_gives_the_same_bits() {
    let here = train(1, 10);
    let there = std::thread::spawn(|| train(1, 10)).join().unwrap();
    assert_eq!(bits(&here), bits(&there));
}

#[test]
fn training_bits_do_not_depend_on_the_thread_count() {
    // Each batch is split into two fixed halves; with one thread they run one
    // after the other, with two side by side. An odd batch has unequal halves.
    let in_pool = |threads: usize, n: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let x = uniform(n * 10, -1.0, 1.0, 21);
            let y = uniform(n * 2, -1.0, 1.0, 22);
            let mut trainer = Trainer::new(Mlp::new(&SIZES, 3), n);
            let losses: Vec<u32> = (0..5).map(|_| trainer.step(&x, &y, 1e-3).to_bits()).collect();
            (losses, bits(trainer.mlp()))
        })
    };
    for n in [1, 2, 37, 256] {
        assert_eq!(in_pool(1, n), in_pool(2, n), "batch of {n}");
    }
    // Called from outside any pool, the step moves onto the global pool's workers first.
    let outside = {
        let (x, y) = (uniform(370, -1.0, 1.0, 21), uniform(74, -1.0, 1.0, 22));
        let mut trainer = Trainer::new(Mlp::new(&SIZES, 3), 37);
        let losses: Vec<u32> = (0..5).map(|_| trainer.step(&x, &y, 1e-3).to_bits()).collect();
        (losses, bits(trainer.mlp()))
    };
    assert_eq!(outside, in_pool(2, 37), "outside the pool");
}

#[test]
fn a_row_gets_the_same_output_alone_or_in_a_batch() {
    // Rollouts run one observation at a time; training and evaluation run
    // batches. Both must see the same policy, bit for bit.
    let mlp = Mlp::new(&SIZES, 2);
    let n = 37;
    let x = uniform(n * 10, -2.0, 2.0, 13);
    let batch = mlp.forward(&x, n);
    for r in 0..n {
        let alone = mlp.forward(&x[r * 10..(r + 1) * 10], 1);
        let alone: Vec<u32> = alone.iter().map(|v| v.to_bits()).collect();
        let in_batch: Vec<u32> = batch[r * 2..(r + 1) * 2].iter().map(|v| v.to_bits()).collect();
        assert_eq!(alone, in_batch, "row {r}");
    }
}

#[test]
fn mlp_is_send_sync_and_clone() {
    fn assert_traits<T: Send + Sync + Clone>() {}
    assert_traits::<Mlp>();
    assert_traits::<Trainer>();
}
