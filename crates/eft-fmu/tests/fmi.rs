//! The exported FMI 2.0 functions, called as an importer calls them: the plant and the
//! controller coupled by a master loop give eft-core's closed-loop simulation to the last
//! bit, and the loop (get, set, step) allocates nothing.
#![allow(unsafe_code)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::ffi::{CString, c_void};

use eft_core::{Command, GroundMotion, Record, Simulation};
use eft_fmu::log::CallbackFunctions;
use eft_fmu::variables::*;
use eft_fmu::*;

struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn allocations() -> usize {
    ALLOCATIONS.with(Cell::get)
}

// SAFETY: forwards every call to the system allocator unchanged; only counts.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

const NO_CALLBACKS: CallbackFunctions = CallbackFunctions {
    logger: None,
    allocate_memory: None,
    free_memory: None,
    step_finished: None,
    component_environment: std::ptr::null_mut(),
};

/// `records/elcentro.csv` in m/s^2 and its interval.
fn elcentro() -> (f64, Vec<f64>) {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../records/elcentro.csv");
    let text = std::fs::read_to_string(path).expect("records/elcentro.csv");
    let mut t = Vec::new();
    let mut a = Vec::new();
    for line in text.lines().skip(1).filter(|l| !l.trim().is_empty()) {
        let mut cols = line.split(',');
        t.push(cols.next().unwrap().trim().parse::<f64>().unwrap());
        a.push(cols.next().unwrap().trim().parse::<f64>().unwrap() * eft_core::G);
    }
    (t[1] - t[0], a)
}

/// An instance of `kind` with `flat`, from a resources directory of its own.
fn instantiate(kind: Kind, flat: &Flat, tag: &str) -> (Component, std::path::PathBuf) {
    let dir = std::env::temp_dir().join(format!("eft-fmu-test-{}-{tag}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let text = resources_text(kind, flat);
    std::fs::write(dir.join(RESOURCE_FILE), &text).unwrap();
    let guid = CString::new(guid(&text)).unwrap();
    let uri = CString::new(format!("file://{}", dir.display())).unwrap();
    // SAFETY: valid NUL-terminated strings and callbacks for the call.
    let c = unsafe {
        fmi2Instantiate(
            c"test".as_ptr(),
            1,
            guid.as_ptr(),
            uri.as_ptr(),
            &NO_CALLBACKS,
            0,
            0,
        )
    };
    assert!(!c.is_null(), "{kind:?} instantiated");
    (c, dir)
}

fn start(c: Component) {
    // SAFETY: a live instance.
    unsafe {
        assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), 0);
        assert_eq!(fmi2EnterInitializationMode(c), 0);
        assert_eq!(fmi2ExitInitializationMode(c), 0);
    }
}

fn get(c: Component, vrs: &[u32], out: &mut [f64]) {
    // SAFETY: a live instance; the arrays hold `vrs.len()` elements.
    assert_eq!(
        unsafe { fmi2GetReal(c, vrs.as_ptr(), vrs.len(), out.as_mut_ptr()) },
        0
    );
}

fn set(c: Component, vrs: &[u32], values: &[f64]) {
    // SAFETY: as `get`.
    assert_eq!(
        unsafe { fmi2SetReal(c, vrs.as_ptr(), vrs.len(), values.as_ptr()) },
        0
    );
}

/// Couple the FMUs of `flat` over `steps` periods of El Centro and compare every sample
/// with eft-core's simulation of the same configuration; returns the allocations made by
/// the loop.
fn coupled_equals_the_simulation(flat: &Flat, steps: usize, tag: &str) -> usize {
    let (dt, a) = elcentro();
    let record = Record { dt, samples: &a };
    let config = eft_fmu::params::config(flat).unwrap();
    let command = GroundMotion::new(record, [flat.command_mass]).unwrap();
    let mut sim = Simulation::new(&config, command).unwrap();
    let at_start = allocations();
    let (plant, pdir) = instantiate(Kind::Plant, flat, &format!("{tag}-plant"));
    let (ctrl, cdir) = instantiate(Kind::Controller, flat, &format!("{tag}-controller"));
    start(plant);
    start(ctrl);
    // The counter sees the instances' allocations (it cannot pass by counting nothing).
    assert!(allocations() > at_start);
    let mut window = [0.0; 2];
    get(ctrl, &[C_WINDOW_S1, C_WINDOW_S2], &mut window);
    let h = 1.0 / flat.controller.clock.rate_hz;
    let outs = [
        P_SENSOR_FORCE,
        P_SENSOR_DISPLACEMENT,
        P_SENSOR_VELOCITY,
        P_SENSOR_ACCELERATION,
        P_DISPLACEMENT,
        P_FORCE,
        P_PRESSURE,
    ];
    let ins = [
        C_SENSOR_FORCE,
        C_SENSOR_DISPLACEMENT,
        C_SENSOR_VELOCITY,
        C_SENSOR_ACCELERATION,
        C_GROUND,
        C_GROUND_S1,
        C_GROUND_S2,
    ];
    let mut y = [0.0; 7];
    let mut u = [0.0; 1];
    let mut input = [0.0; 7];
    let expected: Vec<_> = (0..steps).map(|_| sim.step().unwrap()).collect();
    let before = allocations();
    for (k, e) in expected.iter().enumerate() {
        let t = k as f64 * h;
        get(plant, &outs, &mut y);
        assert_eq!(
            (y[4], y[5], y[6]),
            (e.x[0], e.force[0], e.pressure[0]),
            "sample {k}"
        );
        input[..4].copy_from_slice(&y[..4]);
        input[4] = record.at(t);
        input[5] = record.at(t + window[0]);
        input[6] = record.at(t + window[1]);
        set(ctrl, &ins, &input);
        get(ctrl, &[C_VOLTS], &mut u);
        set(plant, &[P_VOLTS], &u);
        // SAFETY: live instances.
        unsafe {
            assert_eq!(fmi2DoStep(ctrl, t, h, 1), 0);
            assert_eq!(fmi2DoStep(plant, t, h, 1), 0);
        }
        assert_eq!(command.sample(t).force[0], -flat.command_mass * input[4]);
    }
    let allocated = allocations() - before;
    // SAFETY: live instances, not used again.
    unsafe {
        assert_eq!(fmi2Terminate(plant), 0);
        assert_eq!(fmi2Terminate(ctrl), 0);
        fmi2FreeInstance(plant);
        fmi2FreeInstance(ctrl);
    }
    let _ = std::fs::remove_dir_all(pdir);
    let _ = std::fs::remove_dir_all(cdir);
    allocated
}

#[test]
fn the_coupled_default_is_the_simulation_and_stepping_allocates_nothing() {
    assert_eq!(
        coupled_equals_the_simulation(&Flat::default(), 5 * 4096, "default"),
        0
    );
}

#[test]
fn the_coupled_best_compensation_with_two_periods_of_delay_is_the_simulation() {
    let mut flat = Flat::default();
    flat.controller.prediction = eft::EFT_PREDICTION_MODEL;
    let config = eft_fmu::params::config(&flat).unwrap();
    let model = eft_core::MassModel::of(&config.plant.structure, 0);
    flat.controller.model_mass = model.mass;
    flat.controller.model_stiffness = model.stiffness;
    flat.controller.model_damping = model.damping;
    flat.controller.feedforward = 1;
    flat.controller.clock.delay_periods = 2;
    assert_eq!(coupled_equals_the_simulation(&flat, 5 * 4096, "best"), 0);
}

#[test]
fn no_computation_delay_puts_this_instants_volts_on_the_output() {
    let mut flat = Flat::default();
    flat.controller.clock.delay_periods = 0;
    assert_eq!(coupled_equals_the_simulation(&flat, 2 * 4096, "nodelay"), 0);
}

#[test]
fn the_resources_text_reads_back_and_the_guid_follows_it() {
    let mut flat = Flat::default();
    flat.limits.force = f64::INFINITY;
    flat.seed = 77;
    let text = resources_text(Kind::Controller, &flat);
    assert_eq!(parse_resources(&text), Ok((Kind::Controller, flat)));
    assert_eq!(guid(&text), guid(&text));
    assert_ne!(guid(&text), guid(&resources_text(Kind::Plant, &flat)));
    let missing = text.replace("valve.kd = 20.0\n", "");
    assert_eq!(
        parse_resources(&missing).unwrap_err(),
        "parameter `valve.kd` is missing"
    );
    let unknown = format!("{text}valve.kx = 1\n");
    assert!(
        parse_resources(&unknown)
            .unwrap_err()
            .contains("unknown parameter `valve.kx`")
    );
}

#[test]
fn instantiate_refuses_a_wrong_guid_model_exchange_and_a_missing_file() {
    let flat = Flat::default();
    let dir = std::env::temp_dir().join(format!("eft-fmu-test-{}-refuse", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let text = resources_text(Kind::Plant, &flat);
    std::fs::write(dir.join(RESOURCE_FILE), &text).unwrap();
    let uri = CString::new(format!("file://{}", dir.display())).unwrap();
    let good = CString::new(guid(&text)).unwrap();
    let none = CString::new(format!("file://{}/none", dir.display())).unwrap();
    let cases: [(i32, &CString, &CString); 3] = [
        (
            1,
            &CString::new("{00000000-0000-0000-0000-000000000000}").unwrap(),
            &uri,
        ),
        (0, &good, &uri),
        (1, &good, &none),
    ];
    for (kind, g, u) in cases {
        // SAFETY: valid strings and callbacks.
        let c: *mut c_void = unsafe {
            fmi2Instantiate(
                c"x".as_ptr(),
                kind,
                g.as_ptr(),
                u.as_ptr(),
                &NO_CALLBACKS,
                0,
                0,
            )
        };
        assert!(c.is_null());
    }
    let _ = std::fs::remove_dir_all(dir);
}

/// `libeft_fmu.so` exports the FMI functions and none of eft-capi's `eft_*` ones: eft-fmu
/// links eft-capi without its `c-abi` feature. A build that also selects eft-capi (`cargo
/// test --workspace`, or `-p eft-capi -p eft-fmu`) unifies that feature back on; the test
/// then checks that the symbols are there instead, which shows it reads the right file and
/// that the feature is what gates them. The shipped build, `cargo build --release -p
/// eft-cli -p eft-fmu`, selects eft-fmu without eft-capi.
#[cfg(target_os = "linux")]
#[test]
fn the_library_exports_fmi2_and_eft_symbols_only_with_the_c_abi_feature() {
    // Cargo builds the library's crate types in one compiler run, so the shared library
    // beside this test in `deps` is the code under test (`target/*/libeft_fmu.so` is only
    // refreshed by `cargo build`).
    let exe = std::env::current_exe().expect("the test's path");
    let lib = exe.parent().expect("deps directory").join("libeft_fmu.so");
    let elf = std::fs::read(&lib).unwrap_or_else(|e| panic!("{}: {e}", lib.display()));
    let names = exported_symbols(&elf);
    for fmi in [
        "fmi2Instantiate",
        "fmi2DoStep",
        "fmi2GetReal",
        "fmi2FreeInstance",
    ] {
        assert!(names.iter().any(|n| n == fmi), "{fmi} not exported");
    }
    let eft: Vec<&String> = names.iter().filter(|n| n.starts_with("eft_")).collect();
    if eft::EXPORTS_C_FUNCTIONS {
        assert!(
            eft.iter().any(|n| *n == "eft_controller_update"),
            "eft-capi has its c-abi feature, yet {} does not export its functions",
            lib.display()
        );
    } else {
        assert!(eft.is_empty(), "{} exports {eft:?}", lib.display());
    }
}

/// The names an ELF64 little-endian shared library exports: its dynamic symbols that are
/// defined, global or weak, and of default visibility (what `nm -D --defined-only` lists,
/// without depending on binutils being installed).
#[cfg(target_os = "linux")]
fn exported_symbols(elf: &[u8]) -> Vec<String> {
    let u16_at = |o: usize| u16::from_le_bytes([elf[o], elf[o + 1]]) as usize;
    let u32_at = |o: usize| u32::from_le_bytes(elf[o..o + 4].try_into().unwrap()) as usize;
    let u64_at = |o: usize| u64::from_le_bytes(elf[o..o + 8].try_into().unwrap()) as usize;
    assert!(
        elf.starts_with(b"\x7fELF") && elf[4] == 2 && elf[5] == 1,
        "not ELF64 LE"
    );
    let (shoff, shentsize, shnum) = (u64_at(0x28), u16_at(0x3a), u16_at(0x3c));
    let section = |i: usize| shoff + i * shentsize;
    const SHT_DYNSYM: usize = 11;
    let dynsym = (0..shnum)
        .map(section)
        .find(|&h| u32_at(h + 4) == SHT_DYNSYM)
        .expect("a .dynsym section");
    let (offset, size, entsize) = (
        u64_at(dynsym + 24),
        u64_at(dynsym + 32),
        u64_at(dynsym + 56),
    );
    let strtab = u64_at(section(u32_at(dynsym + 40)) + 24);
    (offset..offset + size)
        .step_by(entsize)
        .filter(|&s| {
            let (info, other, shndx) = (elf[s + 4], elf[s + 5], u16_at(s + 6));
            // Binding global (1) or weak (2), visibility default (0), not undefined (0).
            matches!(info >> 4, 1 | 2) && other & 3 == 0 && shndx != 0
        })
        .map(|s| {
            let name = &elf[strtab + u32_at(s)..];
            let end = name.iter().position(|&b| b == 0).expect("NUL-terminated");
            String::from_utf8_lossy(&name[..end]).into_owned()
        })
        .collect()
}
