//! The scene flags the examples share: `--config FILE|JSON`, `--small LX,LZ,LAYERS`
//! and `--footprint LX,LZ` (included by `#[path]` from each example).

use std::path::PathBuf;

use saltation::SceneConfig;

/// Which scene an example runs: the paper's by default.
#[derive(Debug, clap::Args)]
pub struct SceneArgs {
    /// A scene JSON, a file or an object written inline (`SceneConfig`: the
    /// paper's defaults patched by its keys) instead of the paper's; the
    /// example's own flags are set over it.
    #[arg(long, conflicts_with_all = ["small", "footprint"])]
    pub config: Option<PathBuf>,
    /// A small box `LX,LZ,LAYERS` (footprint in D, bed layers), 150 D tall.
    #[arg(long, value_delimiter = ',', conflicts_with = "footprint")]
    pub small: Option<Vec<f64>>,
    /// The paper's box (700 D tall, 12 layers) with the footprint `LX,LZ` in D.
    #[arg(long, value_delimiter = ',')]
    pub footprint: Option<Vec<f64>>,
}

impl SceneArgs {
    /// The scene these flags name (not yet validated against the example's
    /// own settings).
    pub fn scene(&self) -> Result<SceneConfig, String> {
        if let Some(path) = &self.config {
            let text = SceneConfig::json_of_arg(path)
                .map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
            return SceneConfig::from_json(&text)
                .map_err(|e| format!("{}: not a scene configuration: {e}", path.display()));
        }
        if let Some(s) = &self.small {
            let [lx, lz, layers] = s[..] else {
                return Err("--small takes LX,LZ,LAYERS".into());
            };
            return Ok(SceneConfig::small(lx, lz, layers));
        }
        let mut scene = SceneConfig::paper();
        if let Some(f) = &self.footprint {
            let [lx, lz] = f[..] else {
                return Err("--footprint takes LX,LZ".into());
            };
            scene.box_d = [lx, scene.box_d[1], lz];
        }
        Ok(scene)
    }
}
