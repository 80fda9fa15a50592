//! Every committed fuzz seed (`fuzz/corpus/<target>/*`) and every input that once crashed a
//! reader (`fuzz/regressions/<target>/*`) through the same check the fuzz target runs
//! (`tests::fuzz_checks`), on stable, in the ordinary `cargo test`.

use tests::fuzz_checks::{CountingAlloc, TARGETS, counting_alloc_installed};

#[global_allocator]
static ALLOC: CountingAlloc = CountingAlloc;

fn fuzz_dir() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../fuzz")
}

fn inputs(kind: &str, target: &str) -> Vec<std::path::PathBuf> {
    let d = fuzz_dir().join(kind).join(target);
    let mut v: Vec<_> = match std::fs::read_dir(&d) {
        Ok(rd) => rd
            .map(|e| e.unwrap().path())
            .filter(|p| p.is_file() && p.file_name().is_some_and(|n| n != ".gitkeep"))
            .collect(),
        Err(_) => Vec::new(),
    };
    v.sort();
    v
}

/// One test, not one per target: the allocation probe is process-wide, so the checks must
/// not run concurrently.
#[test]
fn every_seed_and_regression_input_passes_its_check() {
    let _ = Box::new(0u8);
    assert!(
        counting_alloc_installed(),
        "the allocation probe is not the global allocator"
    );
    let mut total = 0;
    for (name, check) in TARGETS {
        let seeds = inputs("corpus", name);
        assert!(!seeds.is_empty(), "no seed corpus for fuzz target {name}");
        let regressions = inputs("regressions", name);
        for p in seeds.iter().chain(&regressions) {
            let bytes = std::fs::read(p).unwrap();
            let r = std::panic::catch_unwind(|| check(&bytes));
            assert!(
                r.is_ok(),
                "fuzz target {name}: input {} fails its check",
                p.display()
            );
            total += 1;
        }
        eprintln!(
            "{name}: {} seeds, {} regression inputs",
            seeds.len(),
            regressions.len()
        );
    }
    assert!(total >= TARGETS.len());
}

/// The checks can fail: a reader that panics or allocates per claimed length is caught.
#[test]
fn the_allocation_probe_catches_a_trusted_length() {
    let r = std::panic::catch_unwind(|| {
        tests::fuzz_checks::within_alloc_bound("probe", 16, || vec![0u8; 64 << 20].len())
    });
    assert!(r.is_err(), "a 64 MiB allocation for a 16-byte input passed");
}

/// Writes the seed corpora with our own writers: `cargo test -p tests --test
/// fuzz_regressions -- --ignored write_seed_corpus`. The outputs are committed; each file is a
/// few KB at most.
#[test]
#[ignore = "writes fuzz/corpus/; run by hand when a format changes"]
fn write_seed_corpus() {
    let put = |target: &str, name: &str, bytes: &[u8]| {
        let d = fuzz_dir().join("corpus").join(target);
        std::fs::create_dir_all(&d).unwrap();
        assert!(
            bytes.len() <= 16 << 10,
            "{target}/{name}: seed of {} bytes",
            bytes.len()
        );
        std::fs::write(d.join(name), bytes).unwrap();
    };
    seeds_crg(&put);
    seeds_rpc3(&put);
    seeds_can(&put);
    seeds_pdo(&put);
    seeds_matrices(&put);
    seeds_model_and_log(&put);
    seeds_text(&put);
    seeds_od(&put);
    seeds_meshes(&put);
}

/// Mesh files: what our writers produce (tet10, tet4, wedge-free hex blocks), and hand-
/// written decks in each Nastran field format and an Abaqus input with sets, sections,
/// materials, boundary conditions and a step.
fn seeds_meshes(put: Put) {
    use offline::fe::{self, Material};
    use offline::mesh_io::{abaqus, gmsh, nastran};
    let steel = Material::STEEL;
    let mut tet10 = fe::Mesh::default();
    fe::add_tet_block(
        &mut tet10,
        [2, 1, 1],
        [0.0; 3],
        [0.2, 0.1, 0.1],
        steel,
        true,
    );
    let mut tet4 = fe::Mesh::default();
    fe::add_tet_block(&mut tet4, [1, 1, 1], [0.0; 3], [0.1; 3], steel, false);
    let mut hex = fe::Mesh::default();
    fe::add_block(&mut hex, [2, 1, 1], [0.0; 3], [0.2, 0.1, 0.1], steel);
    for (name, m) in [("tet10", &tet10), ("tet4", &tet4), ("hex8", &hex)] {
        let root: Vec<usize> = (0..m.nodes_m.len())
            .filter(|&a| m.nodes_m[a][0] == 0.0)
            .collect();
        put(
            "nastran",
            &format!("{name}.bdf"),
            nastran::write_solids(m, &steel, &[(1, root.clone())]).as_bytes(),
        );
        let msh = gmsh::write(m, &[("ROOT", root.clone())]);
        put("gmsh", &format!("written_{name}.msh"), msh.as_bytes());
        // The same mesh as binary MSH 4.1 (little-endian; the tet10 block big-endian too).
        put(
            "gmsh",
            &format!("binary_{name}.msh"),
            &gmsh::ascii_to_binary(&msh, false),
        );
        if name == "tet10" {
            put(
                "gmsh",
                "binary_big_endian_tet10.msh",
                &gmsh::ascii_to_binary(&msh, true),
            );
            // A 32-bit Gmsh's file: size_t of 4 bytes.
            put(
                "gmsh",
                "binary_size4_tet10.msh",
                &gmsh::ascii_to_binary_sized(&msh, false, 4),
            );
        }
        put(
            "abaqus",
            &format!("{name}.inp"),
            abaqus::write_solids(m, &steel, &[("ROOT", root)]).as_bytes(),
        );
    }
    // A 3 × 2 plate of MITC4 shells with one triangle pair, as a Gmsh surface mesh.
    let mut plate = fe::Mesh::default();
    for j in 0..3 {
        for i in 0..4 {
            plate.add_node([0.1 * i as f64, 0.1 * j as f64, 0.0]);
        }
    }
    for j in 0..2 {
        for i in 0..3 {
            let q = [i + 4 * j, i + 1 + 4 * j, i + 5 + 4 * j, i + 4 + 4 * j];
            if i == 2 && j == 1 {
                for t in [[q[0], q[1], q[2]], [q[0], q[2], q[3]]] {
                    plate
                        .shells
                        .push(fe::Shell::new(fe::ShellKind::Tri3, &t, steel, 0.002).unwrap());
                }
            } else {
                plate
                    .shells
                    .push(fe::Shell::new(fe::ShellKind::Quad4, &q, steel, 0.002).unwrap());
            }
        }
    }
    let msh = gmsh::write(&plate, &[("EDGE", vec![0, 4, 8])]);
    put("gmsh", "written_plate.msh", msh.as_bytes());
    put(
        "gmsh",
        "binary_plate.msh",
        &gmsh::ascii_to_binary(&msh, false),
    );
    // Small field, built so the 8-column fields line up.
    let sf = |f: &[&str]| -> String {
        let mut l = format!("{:<8}", f[0]);
        for x in &f[1..] {
            l.push_str(&format!("{x:>8}"));
        }
        l + "\n"
    };
    let mut small = String::from(
        "SOL 103\nCEND\nSET 2 = 1 THRU 3\nBEGIN BULK\n$ small field, implicit exponents, a tab, PS\n",
    );
    for (id, x, y, z, ps) in [
        ("1", "0.", "0.", "0.", ""),
        ("2", "1.", "0.", "0.", ""),
        ("3", "0.", "1.", "0.", ""),
        ("5", "2.", "0.", "0.", "456"),
    ] {
        small.push_str(&sf(&["GRID", id, "", x, y, z, "", ps]));
    }
    small.push_str("GRID\t4\t\t0.\t0.\t1.\n");
    small.push_str(&sf(&["CTETRA", "1", "1", "1", "2", "3", "4"]));
    small.push_str(&sf(&["CBAR", "2", "2", "2", "5", "0.", "0.", "1."]));
    small.push_str(&sf(&["PSOLID", "1", "1"]));
    small.push_str(&sf(&["PBAR", "2", "1", "1.-4", "1.-9", "2.-9", "3.-9"]));
    small.push_str(&sf(&["MAT1", "1", "2.1+11", "", ".3", "7.85+3"]));
    small.push_str(&sf(&["CONM2", "4", "5", "", "1.5"]));
    small.push_str(&sf(&["SPC1", "1", "123", "1", "THRU", "3"]));
    small.push_str(&sf(&["PARAM", "AUTOSPC", "YES"]));
    small.push_str("ENDDATA\n");
    put("nastran", "small_field.bdf", small.as_bytes());
    let large = "BEGIN BULK\n\
GRID*                  1                              0.              0.\n\
*                     0.\n\
GRID*                  2                              1.              0.\n\
*                     0.\n\
GRID*                  3                              0.              1.\n\
*                     0.\n\
GRID*                  4                              0.              0.\n\
*                     1.\n\
GRID,5,,0.3,0.3,0.3\n\
CTETRA,1,1,1,2,3,4\n\
PSOLID,1,1\n\
MAT1*,1,2.1E11,,0.3\n\
*,7850.\n\
RBE3,7,,5,123456,1.0,123,1,2\n\
+,3\n\
CONM2,8,5,,2.0\n\
SET1,9,1,2,3\n";
    put("nastran", "large_and_free_field.bdf", large.as_bytes());
    let shell = format!("{large}CQUAD4,10,3,1,2,3,4\nPSHELL,3,1,0.002\n");
    put("nastran", "shell.bdf", shell.as_bytes());
    // RBE3 component codes: REFC 3 on Ci 3 and a second weight group.
    let codes = large.replace(
        "RBE3,7,,5,123456,1.0,123,1,2\n+,3\n",
        "GRID,6,,0.3,0.3,1.5\nRBE3,7,,5,123456,1.0,123,1,2\n+,3\nRBE3,11,,6,3,1.0,3,1,2\n+,2.5,3,3,4\n",
    );
    put("nastran", "rbe3_codes.bdf", codes.as_bytes());
    let inp = "*HEADING\nhand-written\n** comment\n*NODE, NSET=ALLN\n1, 0., 0., 0.\n2, 1., 0., 0.\n\
3, 0., 1., 0.\n4, 0., 0., 1.\n5, 1., 1., 0.\n6, 1., 0., 1.\n7, 0., 1., 1.\n\
*ELEMENT, TYPE=C3D6, ELSET=W\n1, 1, 2, 3, 4, 6, 7\n\
*NSET, NSET=BASE, GENERATE\n1, 3, 1\n*NSET, NSET=BOTH\nBASE, 4\n*ELSET, ELSET=ALLE\nW\n\
*SOLID SECTION, ELSET=ALLE, MATERIAL=STEEL\n\
*MATERIAL, NAME=STEEL\n*ELASTIC\n2.1e11, 0.3\n*DENSITY\n7850.\n\
*BOUNDARY\nBASE, ENCASTRE\n4, 1, 3\n*STEP\n*FREQUENCY\n10\n*END STEP\n";
    put("abaqus", "hand.inp", inp.as_bytes());
    let shell = inp.replace(
        "*NSET, NSET=BASE",
        "*ELEMENT, TYPE=S3, ELSET=SH\n2, 2, 5, 3\n*SHELL SECTION, ELSET=SH, MATERIAL=STEEL\n0.002, 5\n*NSET, NSET=BASE",
    );
    put("abaqus", "shell.inp", shell.as_bytes());
    // Couplings: an element-based surface with *KINEMATIC, a node-based one with weights
    // and *DISTRIBUTING with a DOF range.
    let coupling = inp.replace(
        "*BOUNDARY\nBASE, ENCASTRE\n4, 1, 3\n",
        "*NODE, NSET=HUB\n20, 0.3, 0.3, -0.2\n*NODE\n21, 0.3, 0.3, 1.2\n\
*SURFACE, NAME=BOT, TYPE=ELEMENT\nW, S1\n1, S1\n\
*SURFACE, NAME=TOPN, TYPE=NODE\n4, 2.0\n6\n7, 0.5\n\
*COUPLING, CONSTRAINT NAME=FOOT, REF NODE=HUB, SURFACE=BOT\n*KINEMATIC\n1, 3\n\
*COUPLING, CONSTRAINT NAME=CAP, REF NODE=21, SURFACE=TOPN, INFLUENCE RADIUS=5.\n\
*DISTRIBUTING, WEIGHTING METHOD=UNIFORM\n1, 3\n5\n\
*BOUNDARY\nHUB, ENCASTRE\n",
    );
    put("abaqus", "coupling.inp", coupling.as_bytes());
}

/// EDS/DCF files (our virtual drive's, and a hand-written one with $NODEID, limits,
/// CompactSubObj and a DCF section) and SDO request sequences into a drive.
fn seeds_od(put: Put) {
    use rig_io::sdo::ClientTransfer;
    let rig = rig_io::rig::RigConfig::default_for(rig_io::rig::RigMode::Road);
    let a = &rig.actuators[0];
    let fd = rig.buses[rig.bus_index(&a.bus).expect("validated rig")].fd;
    let drive = rig_io::drive::VirtualDrive::for_actuator(a, rig.dt_s(), fd);
    let eds = rig_io::drive_od::eds(drive.od());
    put(
        "eds",
        "drive.eds",
        rig_io::eds::write_eds(&eds).unwrap().as_bytes(),
    );
    put(
        "eds",
        "drive.dcf",
        rig_io::eds::write_dcf(&eds, 1).unwrap().as_bytes(),
    );
    let hand = "; hand-written\n[DeviceInfo]\nVendorNumber=0x1234\nNrOfRXPDO=1\n\
        [DeviceComissioning]\nNodeID=3\n[MandatoryObjects]\nSupportedObjects=1\n1=0x1000\n\
        [1000]\nParameterName=Device type\nDataType=0x0007\nAccessType=ro\nDefaultValue=0x20192 ; 402\n\
        [1400]\nParameterName=RPDO1\nObjectType=0x9\n[1400sub0]\nParameterName=n\nDataType=5\nAccessType=ro\nDefaultValue=1\n\
        [1400sub1]\nParameterName=COB-ID\nDataType=0x0007\nAccessType=rw\nDefaultValue=$NODEID+0x200\nParameterValue=0x80000203\n\
        [607A]\nParameterName=Target\nDataType=0x0004\nAccessType=rww\nPDOMapping=1\nLowLimit=-1000\nHighLimit=0x3E8\nDefaultValue=-5\n\
        [1F50]\nParameterName=Program\nObjectType=0x8\nCompactSubObj=2\nDataType=0x000F\nAccessType=rw\n[1F50Name]\nNrOfEntries=1\n1=first\n";
    put("eds", "hand.dcf", hand.as_bytes());
    // SDO: expedited and segmented uploads and downloads, the CiA 402 walk, NMT start
    // (0xEF) and SYNC + tick (0xEE), an abort, a short frame (0xF3 + 3 bytes).
    let mut seq: Vec<u8> = Vec::new();
    let exchange = |seq: &mut Vec<u8>,
                    d: &mut rig_io::drive::VirtualDrive,
                    (mut t, mut f): (ClientTransfer, rig_io::Frame)| loop {
        seq.extend_from_slice(f.data());
        let mut reply = None;
        d.on_frame(&f, &mut |r| {
            if r.id() == 0x581 {
                reply = Some(r)
            }
        });
        match t.on_response(&reply.unwrap()) {
            Ok(Some(rig_io::sdo::Step::Send(n))) => f = n,
            _ => break,
        }
    };
    let mut d = drive.clone();
    d.boot(&mut |_| {});
    exchange(&mut seq, &mut d, ClientTransfer::upload(1, 0x1000, 0));
    exchange(&mut seq, &mut d, ClientTransfer::upload(1, 0x1008, 0));
    exchange(
        &mut seq,
        &mut d,
        ClientTransfer::download(1, 0x2100, 0, b"renamed actuator"),
    );
    seq.push(0xEF);
    for cw in [6u16, 7, 0x0F] {
        exchange(
            &mut seq,
            &mut d,
            ClientTransfer::download(1, 0x6040, 0, &cw.to_le_bytes()),
        );
    }
    exchange(
        &mut seq,
        &mut d,
        ClientTransfer::download(1, 0x607A, 0, &1000i32.to_le_bytes()),
    );
    seq.extend_from_slice(&[0xEE, 0xEE]);
    exchange(&mut seq, &mut d, ClientTransfer::upload(1, 0x6064, 0));
    exchange(
        &mut seq,
        &mut d,
        ClientTransfer::download(1, 0x1A00, 1, &0x1000_0020u32.to_le_bytes()),
    );
    seq.extend_from_slice(&[0x80, 0, 0x10, 0, 0, 0, 4, 5]);
    seq.extend_from_slice(&[0xF3, 0x40, 0x00, 0x10]);
    put("sdo_server", "session.bin", &seq);
}

fn repo() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn seeds_matrices(put: Put) {
    use offline::matrix_io::{CscMatrix, mtx, op4};
    let k = CscMatrix::from_triplets(
        4,
        4,
        vec![
            (0, 0, 2.0),
            (1, 0, -1.0),
            (0, 1, -1.0),
            (1, 1, 2.0),
            (2, 2, 1.5e6),
            (3, 3, 1e-3),
            (3, 2, 0.25),
            (2, 3, 0.25),
        ],
    );
    let r = CscMatrix::from_triplets(3, 5, vec![(0, 0, 1.0), (2, 4, -3.5), (1, 2, 7.0)]);
    for (name, layout) in [
        ("dense", op4::Op4Layout::Dense),
        ("bigmat", op4::Op4Layout::Bigmat),
    ] {
        let mut out = Vec::new();
        op4::write_ascii(&mut out, &[("KAA", &k), ("R", &r)], layout).unwrap();
        put("op4", &format!("ascii_{name}.op4"), &out);
    }
    // Binary OP4 (we read it but do not write it): the small Nastran- and pyyeti-written
    // files of offline/tests/data/op4 (BSD-3-Clause, see the LICENSE file there).
    for f in [
        "double_bigmat_be",
        "double_nonbigmat_le",
        "single_nonbigmat_be",
        "single_bigmat_le_i64",
        "single_dense_be",
        "rdbin",
    ] {
        let bytes = std::fs::read(repo().join(format!("offline/tests/data/op4/{f}.op4"))).unwrap();
        put("op4", &format!("{f}.op4"), &bytes);
    }
    let mut out = Vec::new();
    mtx::write(&mut out, &k, true).unwrap();
    put("mtx", "symmetric.mtx", &out);
    let mut out = Vec::new();
    mtx::write(&mut out, &r, false).unwrap();
    put("mtx", "general.mtx", &out);
    put(
        "mtx",
        "array.mtx",
        b"%%MatrixMarket matrix array real general\n% comment\n2 3\n1.0\n0\n-2.5e3\n4\n0.0\n6\n",
    );
    put(
        "mtx",
        "skew_integer.mtx",
        b"%%MatrixMarket matrix coordinate integer skew-symmetric\n3 3 2\n2 1 5\n3 2 -1\n",
    );
}

fn seeds_model_and_log(put: Put) {
    use rt_core::log::{self, LogHeader, Record};
    use rt_core::{model::TireParams, synth};
    let car = synth::full_car(
        &synth::CarParams::default(),
        &TireParams::default(),
        2,
        true,
        1,
    );
    put("model", "small_car.vpgm", &car.encode().unwrap());
    // The header every logged run writes, of this car, with three of its channels (the
    // seed stays a few KB).
    let header = LogHeader::for_run(
        Some((&car, 0x1234_5678)),
        log::RunIdentity {
            tire: "ring",
            clock: "stepped",
            seed: 1,
            speed_mps: 13.9,
            planned_cycles: 3,
        },
        vec!["FL.fz_n".into(), "FR.fz_n".into(), "FL.z_m".into()],
        3,
        None,
    );
    let mut b = log::file_header().to_vec();
    log::encode_frame(&Record::Header(header), &mut b);
    for cycle in 0..3u64 {
        log::encode_frame(
            &Record::Channels {
                cycle,
                offset: 0,
                vals: vec![3500.0, 3480.5, -0.01],
            },
            &mut b,
        );
        log::encode_frame(
            &Record::Modal {
                cycle,
                offset: 0,
                vals: vec![1e-3, -2e-4],
            },
            &mut b,
        );
        log::encode_frame(
            &Record::Modal {
                cycle,
                offset: 2,
                vals: vec![5e-5],
            },
            &mut b,
        );
    }
    log::encode_frame(
        &Record::Event {
            cycle: 2,
            code: 3,
            channel: 1,
            detail: 7,
        },
        &mut b,
    );
    log::encode_frame(&Record::Dropped { total: 1 }, &mut b);
    let complete_len = b.len();
    log::encode_frame(
        &Record::Footer {
            cycles: 3,
            dropped: 1,
            overruns: 0,
            state: "stopped".into(),
        },
        &mut b,
    );
    put("runlog", "complete.vpglog", &b);
    put("runlog", "torn.vpglog", &b[..complete_len + 5]);
}

fn seeds_text(put: Put) {
    for f in ["c_segment_sedan", "thesis_scale"] {
        put(
            "vehicle_toml",
            &format!("{f}.toml"),
            &std::fs::read(repo().join(format!("vehicles/{f}.toml"))).unwrap(),
        );
    }
    for f in ["hil-damper", "road-4poster"] {
        put(
            "rig_toml",
            &format!("{f}.toml"),
            &std::fs::read(repo().join(format!("rigs/{f}.toml"))).unwrap(),
        );
    }
    let f1 =
        rig_io::Frame::classic(0x181, &[0x12, 0x03, 0x37, 0x02, 0x10, 0x00, 0xC4, 0x09]).unwrap();
    let f2 = rig_io::Frame::fd(0x201, &[1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12], true).unwrap();
    let f3 = rig_io::Frame::classic(0x080, &[]).unwrap();
    let mut text = String::new();
    for (i, f) in [f1, f2, f3].iter().enumerate() {
        text += &rig_io::candump::format_line(1_700_000_000.0 + i as f64 * 1e-3, "vcan0", f);
        text.push('\n');
    }
    put("candump", "capture.log", text.as_bytes());
}

type Put<'a> = &'a dyn Fn(&str, &str, &[u8]);

fn seeds_crg(put: Put) {
    use profiles::{crg, surface::Surface};
    // A small bumpy road: 12 stations × 3 long sections, one missing height.
    let mut z: Vec<f32> = (0..36).map(|i| 0.01 * ((i as f32) * 0.7).sin()).collect();
    z[7] = f32::NAN;
    let regular = Surface {
        u0_m: 5.0,
        du_m: 0.25,
        nu: 12,
        v_m: vec![-1.0, 0.0, 1.0],
        z_m: z.clone(),
    };
    let irregular = Surface {
        v_m: vec![-0.8, 0.1, 0.9],
        ..regular.clone()
    };
    for enc in [
        crg::Encoding::Krbi,
        crg::Encoding::Kdbi,
        crg::Encoding::Lrfi,
        crg::Encoding::Ldfi,
    ] {
        let name = enc.name().to_ascii_lowercase();
        put(
            "crg",
            &format!("{name}.crg"),
            &crg::write(&regular, enc, "fuzz seed").unwrap(),
        );
        put(
            "crg",
            &format!("{name}_at_v.crg"),
            &crg::write(&irregular, enc, "fuzz seed").unwrap(),
        );
    }
    // Hand-written headers for what our writer never emits: centred sections, reference line
    // slope and banking channels, comments, OPTS/MODS sections, a file reference.
    put(
        "crg",
        "minimal_centred_lrfi.crg",
        b"$CT\nminimal\n$ROAD_CRG\nREFERENCE_LINE_INCREMENT = 1.0\nLONG_SECTION_V_INCREMENT = 0.50\n$\n$KD_Definition\n#:LRFI\nD:long section 1,m\nD:long section 2,m\nD:long section 3,m\n$\n$$$$\n 0.0000000 0.0111111 0.0222222\n *missing*-0.0111111 0.0000000\n",
    );
    put(
        "crg",
        "slope_banking_ldfi.crg",
        b"* comment line\n$CT ! title\nslope and banking\n$ROAD_CRG\nreference_line_start_u = 0.0\nREFERENCE_LINE_END_U = 2.0D0\nREFERENCE_LINE_INCREMENT = 1.0 ! m\nREFERENCE_LINE_START_Z = 0.5\nLONG_SECTION_V_RIGHT = -1.0\nLONG_SECTION_V_LEFT = 1.0\n$ROAD_CRG_OPTS\nBORDER_MODE_U = 2\n$ROAD_CRG_MODS\nSCALE_Z = 1.0\n$KD_Definition\n#:LDFI\nD:reference line slope,m/m\nD:reference line banking,m/m\nD:reference line phi,rad\nD:long section 1,m\nD:long section 2,m\n$\n$$$$$$$$$$$$$$$$$$$$\n             0.01000             0.00000             0.00000             0.10000\n             0.20000\n             0.02000             0.01000             0.00000             0.10000\n             0.20000\n             0.03000             0.02000             0.00000             0.10000\n             0.20000\n",
    );
    put(
        "crg",
        "file_reference.crg",
        b"$CT\nreference only\n$ROAD_CRG_FILE\nother.crg\n$\n",
    );
}

fn seeds_rpc3(put: Put) {
    use profiles::rpc3::{self, DataType, TimeHistory};
    let th = TimeHistory {
        dt_s: 1.0 / 512.0,
        time_type: "DRIVE".into(),
        names: vec!["FL".into(), "FR".into()],
        units: vec!["m".into(), "m".into()],
        data: (0..2)
            .map(|c| {
                (0..40)
                    .map(|i| 0.01 * ((i + 3 * c) as f64 * 0.3).sin())
                    .collect()
            })
            .collect(),
    };
    // PTS_PER_FRAME is 1024: one frame of 2 channels, a few KB per file.
    put(
        "rpc3",
        "drive_short_integer.rsp",
        &rpc3::write(&th, DataType::ShortInteger).unwrap(),
    );
    put(
        "rpc3",
        "drive_float.rsp",
        &rpc3::write(&th, DataType::FloatingPoint).unwrap(),
    );
}

fn seeds_can(put: Put) {
    use rig_io::canopen::{Message, NmtCommand, NmtState};
    use tests::fuzz_checks::CAN_RECORD_LEN;
    // One 72-byte canfd_frame record per frame; res0 bit 0: to the drives, bit 1: fix the
    // E2E CRC; res1: cycles to run after it.
    let rec = |f: rig_io::Frame, to_drives: bool, cycles: u8| {
        let mut r = [0u8; CAN_RECORD_LEN];
        r[..4].copy_from_slice(&(f.id() as u32).to_le_bytes());
        r[4] = f.len() as u8;
        r[5] = if f.is_fd() {
            0x04 | f.is_brs() as u8
        } else {
            0
        };
        r[6] = to_drives as u8 | 2;
        r[7] = cycles;
        r[8..8 + f.len()].copy_from_slice(f.data());
        r
    };
    let err = |class: u32, d1: u8| {
        let mut r = [0u8; CAN_RECORD_LEN];
        r[..4].copy_from_slice(&(0x2000_0000 | class).to_le_bytes());
        r[4] = 8;
        r[9] = d1;
        r[7] = 1;
        r
    };
    let enc = |m: Message, fd: bool| m.encode(fd).unwrap();
    // PDOs in the default road rig's mapping (E2E; TPDO with the load cell, CAN FD).
    let rig = rig_io::rig::RigConfig::default_for(rig_io::rig::RigMode::Road);
    let fb = |node: u8, sw, counter| {
        let a = &rig.actuators[node as usize - 1];
        let c = a.tpdo_codec(true).unwrap();
        c.encode_tpdo(counter, sw, a.scaling().feedback_inc(0.012), 2500.0)
            .unwrap()
            .0
    };
    let sp = |node: u8, cw, counter, fd| {
        let a = &rig.actuators[node as usize - 1];
        let c = a.rpdo_codec(fd).unwrap();
        c.encode_rpdo(counter, cw, a.scaling().target_inc(-0.004))
            .unwrap()
    };
    let seeds: Vec<(&str, Vec<[u8; CAN_RECORD_LEN]>)> = vec![
        (
            "controller_feedback",
            vec![
                rec(fb(1, 0x0237, 9), false, 1),
                rec(fb(2, 0x0008, 10), false, 1),
            ],
        ),
        (
            "controller_heartbeat_emcy",
            vec![
                rec(
                    enc(
                        Message::Heartbeat {
                            node: 3,
                            state: NmtState::BootUp,
                        },
                        false,
                    ),
                    false,
                    1,
                ),
                rec(
                    enc(
                        Message::Emcy {
                            node: 1,
                            code: 0x8611,
                            register: 0x81,
                            info: [1, 0, 0, 0, 0],
                        },
                        false,
                    ),
                    false,
                    1,
                ),
            ],
        ),
        (
            "controller_error_frames",
            vec![err(0x004, 0x20), err(0x040, 0), err(0x200, 0)],
        ),
        (
            "drives_nmt_sync",
            vec![
                rec(
                    enc(
                        Message::Nmt {
                            command: NmtCommand::Stop,
                            node: 0,
                        },
                        false,
                    ),
                    true,
                    0,
                ),
                rec(enc(Message::Sync { counter: 3 }, false), true, 1),
                rec(enc(Message::Sync { counter: 0 }, false), true, 1),
                rec(
                    enc(
                        Message::Nmt {
                            command: NmtCommand::ResetNode,
                            node: 2,
                        },
                        false,
                    ),
                    true,
                    2,
                ),
            ],
        ),
        (
            "drives_setpoints",
            vec![
                rec(sp(1, 0x000F, 8, true), true, 0),
                rec(sp(1, 0x0080, 9, true), true, 1),
                rec(sp(4, 0x0006, 3, false), true, 1),
            ],
        ),
    ];
    for (name, recs) in seeds {
        put("can_frames", name, &recs.concat());
    }
}

fn seeds_pdo(put: Put) {
    use rig_io::pdo::{
        Direction, MappedObject, MappingKind, OBJ_LOAD_CELL, OBJ_TORQUE_ACTUAL, builtin_mapping,
    };
    // flags (bit 0 TPDO, 1 FD, 2 force follows, 3 signed), count, entries, force, frames.
    let input =
        |flags: u8, objs: &[MappedObject], force: Option<MappedObject>, frames: &[&[u8]]| {
            let mut v = vec![flags, objs.len() as u8];
            for o in objs.iter().chain(force.iter()) {
                v.extend_from_slice(&o.entry().to_le_bytes());
            }
            for f in frames {
                v.push(f.len() as u8);
                v.extend_from_slice(f);
            }
            v
        };
    let lc = MappedObject::new(OBJ_LOAD_CELL, 0, 16);
    let tq = MappedObject::new(OBJ_TORQUE_ACTUAL, 0, 16);
    let std_r = builtin_mapping(MappingKind::Standard, Direction::Rpdo, None);
    let std_t = builtin_mapping(MappingKind::Standard, Direction::Tpdo, None);
    let e2e_t = builtin_mapping(MappingKind::E2e, Direction::Tpdo, None);
    let mut e2e_lc = e2e_t.clone();
    e2e_lc.push(lc).unwrap();
    let mut std_tq = std_t.clone();
    std_tq.push(tq).unwrap();
    let vendor = [
        MappedObject::new(0x2200, 1, 4),
        MappedObject::new(0x6040, 0, 16),
        MappedObject::new(0x607A, 0, 32),
    ];
    let seeds: Vec<(&str, Vec<u8>)> = vec![
        (
            "standard_rpdo",
            input(0, &std_r, None, &[&[0x0F, 0, 0xE8, 3, 0, 0], &[0; 8]]),
        ),
        (
            "standard_tpdo",
            input(1, &std_t, None, &[&[0x27, 6, 0x78, 0x56, 0x34, 0x12], &[1]]),
        ),
        (
            "torque_tpdo",
            input(
                1 | 4 | 8,
                &std_tq,
                Some(tq),
                &[&[0x27, 2, 1, 0, 0, 0, 0xB0, 0xFF]],
            ),
        ),
        (
            "e2e_fd_load_cell",
            input(
                1 | 2 | 4 | 8,
                &e2e_lc,
                Some(lc),
                &[&[0; 12], &[0xFF; 12], &[0; 10]],
            ),
        ),
        (
            "vendor_unaligned",
            input(0, &vendor, None, &[&[0xF0, 0, 0, 0, 0, 0, 0]]),
        ),
        (
            "too_many_objects",
            input(0, &[MappedObject::new(0x2200, 1, 8); 9], None, &[]),
        ),
    ];
    for (name, bytes) in seeds {
        put("pdo_mapping", name, &bytes);
    }
}

/// The regression inputs of issue #9's last findings are refused for the right reason, with
/// the field named (not just "some error"), or read with nothing lost.
#[test]
fn regression_inputs_name_the_field_they_break() {
    let read = |p: &str| std::fs::read(fuzz_dir().join("regressions").join(p)).unwrap();
    let op4 = |p: &str| {
        offline::matrix_io::op4::parse(&read(p), p)
            .map(|_| ())
            .unwrap_err()
            .to_string()
    };
    // A 154-byte ASCII file announcing 5·10^7 columns.
    let e = op4("op4/ascii_ncol_5e7.op4");
    assert!(e.contains(":1:") && e.contains("NCOL 50000000"), "{e}");
    // A column record whose word count NW overflowed when turned into bytes.
    let e = op4("op4/column_nw_overflow.op4");
    assert!(
        e.contains("byte offset 60") && e.contains("NW 9126003052178834176"),
        "{e}"
    );
    let e = offline::matrix_io::mtx::parse(&read("mtx/coordinate_1e11_columns.mtx"), "c.mtx")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("c.mtx:2") && e.contains("column count 100000000000"),
        "{e}"
    );

    use rt_core::log::{LogError, parse};
    match parse(&read("runlog/nan_dt_s.vpglog")) {
        Err(LogError::BadHeader {
            field: "dt_s",
            value,
            ..
        }) => assert_eq!(value, "NaN"),
        other => panic!("a NaN cycle period: {other:?}"),
    }
    // u32::MAX modes claimed, 3 per cycle in the file: no cycle is complete, nothing else lost.
    let p = parse(&read("runlog/modes_u32_max.vpglog")).unwrap();
    assert_eq!(p.header.modes, u32::MAX);
    assert!(p.modal_rows().is_empty());
    assert_eq!(p.rows().len() as u64, p.summary().records);
    assert!(p.summary().records > 0);
    // A NaN channel value is data: it comes back bit for bit.
    let p = parse(&read("runlog/nan_channel_value.vpglog")).unwrap();
    let nan_rows = p
        .rows()
        .iter()
        .filter(|(_, v)| v.iter().any(|x| x.is_nan()))
        .count();
    let has_nan = p.records.iter().any(|r| {
        matches!(r, rt_core::log::Record::Channels { vals, .. } if vals.iter().any(|x| x.is_nan()))
    });
    assert!(has_nan, "the input holds a NaN channel value");
    assert!(nan_rows <= 1);
    // A channel chunk beyond the header's channels, then the rest of that cycle: summary and
    // rows agree on which cycles are complete (they once counted chunks differently).
    let p = parse(&read("runlog/chunk_outside_channels.vpglog")).unwrap();
    assert_eq!(p.rows().len() as u64, p.summary().records);

    // Fixed-width fields are cut by byte: a multi-byte character is refused where it is.
    let e = op4("op4/non_ascii_in_field.op4");
    assert!(e.contains("byte offset") && e.contains("not ASCII"), "{e}");
    // Every number of a model is checked at load, attachment positions included. The inputs
    // are of this build's model format (a format change must rewrite them, or they would
    // only test the version check).
    for (file, field) in [
        ("model/nan_attachment_position.vpgm", ").position_m[1]"),
        ("model/nan_magic_formula_e.vpgm", ".tire.mf.e"),
    ] {
        let bytes = read(file);
        assert_eq!(
            bytes[8..12],
            rt_core::model::FORMAT_VERSION.to_le_bytes(),
            "{file}: rewrite it for this model format"
        );
        let e = rt_core::model::Model::decode(&bytes)
            .unwrap_err()
            .to_string();
        assert!(e.contains(field) && e.contains("NaN"), "{file}: {e}");
    }
}
