//! Records the git revision for the run metadata (`SPH_GIT_REVISION`), when built in a git checkout.

fn main() {
    let git = |args: &[&str]| {
        std::process::Command::new("git")
            .args(args)
            .output()
            .ok()
            .filter(|o| o.status.success())
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
    };
    if let Some(revision) = git(&["rev-parse", "--short=12", "HEAD"]) {
        let dirty = git(&["status", "--porcelain", "--untracked-files=no"]).is_some_and(|s| !s.is_empty());
        println!("cargo:rustc-env=SPH_GIT_REVISION={revision}{}", if dirty { "-dirty" } else { "" });
    }
    // Rebuild when HEAD moves (a commit or a checkout); only paths that exist, or cargo reruns every build.
    let mut watched = false;
    if let Some(dir) = git(&["rev-parse", "--absolute-git-dir"]) {
        for path in ["HEAD", "index"] {
            let p = std::path::Path::new(&dir).join(path);
            if p.exists() {
                println!("cargo:rerun-if-changed={}", p.display());
                watched = true;
            }
        }
    }
    if !watched {
        println!("cargo:rerun-if-changed=build.rs");
    }
}
