//! The derived numbers of docs/model.md from the paper's Table 2 presets.

use eft_core::hydraulics::{Actuator, FlowLaw, Valve, ValveDrive, force_loop_pole};

fn close(got: f64, want: f64, rel: f64) {
    assert!(
        ((got - want) / want).abs() <= rel,
        "got {got}, want {want} within {}%",
        rel * 100.0
    );
}

#[test]
fn drive_chains_give_the_papers_valve_gains() {
    close(ValveDrive::PAPER_TWO_STAGE.kc(), 0.5, 1e-12);
    close(ValveDrive::PAPER_THREE_STAGE.kc(), 0.07, 1e-12);
}

#[test]
fn rated_flows_match_table_2() {
    // q_max = ks sqrt(ps / pd): Table 2 lists 2.99 and 8.98 L/s.
    close(Valve::gpm30(FlowLaw::Linear).q_max, 2.99e-3, 2e-3);
    close(Valve::gpm90(FlowLaw::Linear).q_max, 8.98e-3, 2e-3);
    close(Valve::gpm15(FlowLaw::Linear).q_max, 1.49e-3, 5e-3);
}

#[test]
fn actuator_derived_numbers() {
    let a = Actuator::paper();
    close(a.hydraulic_stiffness(), 1.569e8, 1e-3);
    close(a.stroke(), 0.304, 2e-3);
    close(a.force_capacity(), 299e3, 2e-3);
}

#[test]
fn force_loop_poles_of_the_presets() {
    let a = Actuator::paper();
    close(
        force_loop_pole(&a, &Valve::gpm30(FlowLaw::Linear), 2.8e-5),
        377.0,
        3e-3,
    );
    // 158.5 /s (docs/model.md); Table 2's rounded q_max = 8.98 L/s gives 158.7.
    close(
        force_loop_pole(&a, &Valve::gpm90(FlowLaw::Linear), 2.8e-5),
        159.0,
        5e-3,
    );
}
