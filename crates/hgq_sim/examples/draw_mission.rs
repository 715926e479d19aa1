//! ASCII picture of one mission (debugging aid): `draw_mission SCENARIO SEED`.
use hgq_sim::mission::{run_mission, MissionConfig};
use hgq_sim::scenario::Scenario;

fn main() {
    let a: Vec<String> = std::env::args().skip(1).collect();
    let sc = Scenario::load(&a[0]).unwrap();
    let seed = a.get(1).and_then(|s| s.parse().ok()).unwrap_or(1);
    let noise = seed != 0;
    let mut cfg = MissionConfig {
        seed,
        noise,
        ..Default::default()
    };
    if let Ok(js) = std::env::var("HGQ_SELECTOR") {
        cfg.selector = serde_yaml::from_str(&js).expect("HGQ_SELECTOR");
    }
    let r = run_mission(&sc, &cfg, &mut |_, _| {}).unwrap();
    let w = sc.world();
    let (nx, ny) = (w.grid.shape[0], w.grid.shape[1]);
    let mut g = vec![vec!['.'; nx]; ny];
    for c in w.obstacle_cells() {
        g[c.y as usize][c.x as usize] = '#';
    }
    for p in &r.new_obstacle_points {
        g[p.y as usize][p.x as usize] = 'N';
    }
    for p in &r.known_obstacles {
        let ch = &mut g[p.y as usize][p.x as usize];
        if *ch != 'N' && *ch != '#' {
            *ch = 'k';
        }
    }
    println!(
        "known {:?}",
        r.known_obstacles
            .iter()
            .map(|p| (p.x, p.y))
            .collect::<Vec<_>>()
    );
    for (k, f) in r.followed.iter().enumerate() {
        for p in f {
            let ch = &mut g[p.y as usize][p.x as usize];
            if *ch == '.' {
                *ch = char::from_digit(k as u32 % 10, 10).unwrap();
            }
        }
    }
    for p in &r.trajectory {
        let ch = &mut g[p.y as usize][p.x as usize];
        if *ch == '.' {
            *ch = '*';
        }
    }
    for row in g.iter().rev() {
        println!("{}", row.iter().collect::<String>());
    }
    println!(
        "collisions at {:?}",
        r.collision_points
            .iter()
            .map(|p| (p.x, p.y))
            .collect::<Vec<_>>()
    );
    println!(
        "switch points {:?}",
        r.switch_points
            .iter()
            .map(|p| (p.x, p.y))
            .collect::<Vec<_>>()
    );
    println!(
        "reached {} coll {} clr {:.2} sw {} t {:.1}",
        r.reached_goal, r.collisions, r.min_clearance, r.switches, r.mission_s
    );
}
