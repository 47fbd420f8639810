use apprentice_learn::fig5;
fn main() {
    let sizes: Vec<u32> = std::env::args().nth(1).unwrap_or("5,10,15".into()).split(',').map(|s| s.parse().unwrap()).collect();
    let opts = fig5::Fig5Options { sizes, repeats: 1, ..Default::default() };
    let rows = fig5::run(&opts, &mut |d, t, w| eprintln!("{d}/{t} {w}")).unwrap();
    println!("{}", fig5::table(&rows));
    std::fs::write("/tmp/plots/fig5.svg", fig5::figure(&rows)).unwrap();
}
