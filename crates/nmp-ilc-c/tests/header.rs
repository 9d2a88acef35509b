//! The committed header `include/nmp_ilc.h` is what cbindgen generates from the crate now: this test fails
//! when it differs (a changed function or struct without the header regenerated). `NMP_ILC_BLESS=1` writes
//! the new header instead.

use std::path::Path;

#[test]
fn the_committed_header_is_what_cbindgen_generates() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    let config = cbindgen::Config::from_file(dir.join("cbindgen.toml")).expect("cbindgen.toml");
    let bindings = cbindgen::Builder::new()
        .with_config(config)
        .with_src(dir.join("src/lib.rs"))
        .generate()
        .expect("cbindgen generates the header");
    let mut generated = Vec::new();
    bindings.write(&mut generated);
    let path = dir.join("include/nmp_ilc.h");
    if std::env::var_os("NMP_ILC_BLESS").is_some() {
        std::fs::write(&path, &generated).expect("write the header");
        return;
    }
    let committed = std::fs::read(&path).unwrap_or_default();
    assert!(
        committed == generated,
        "{} is stale: regenerate it with `NMP_ILC_BLESS=1 cargo test -p nmp-ilc-c --test header` and commit it",
        path.display()
    );
    // The header declares what the C examples use.
    let text = String::from_utf8(generated).expect("UTF-8");
    for name in ["nmp_ilc_step", "nmp_ilc_last_error", "NMP_ILC_ABI_VERSION", "NMP_ILC_STATUS_IN_USE", "NmpIlcMetrics"]
    {
        assert!(text.contains(name), "the header lacks {name}");
    }
}
