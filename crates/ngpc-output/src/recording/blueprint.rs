//! The recording's layout: the 3D view beside three linked plots, written as a blueprint of its
//! own with deterministic ids, so that reruns of one scenario open on the same layout.

use rerun::blueprint::components::{
    AutoViews, ColumnShare, ContainerKind, Corner2D, IncludedContent, QueryExpression,
    RootContainer, ViewClass,
};
use rerun::external::re_sdk_types::blueprint::archetypes::{
    ContainerBlueprint, PanelBlueprint, PlotLegend, ScalarAxis, ViewBlueprint, ViewContents,
    ViewportBlueprint,
};
use rerun::{RecordingStream, RecordingStreamBuilder};

use super::file::APP_ID;
use super::legend::{Corner, Extents, plots};
use super::scene::entity_path;
use crate::RunDesc;
use ngpc_sim::naming::Naming;

/// A slider plot below the first shows its legend with at most this many entries (the first,
/// which names the runs, always does).
const LEGEND_MAX_ENTRIES: usize = 4;

/// How a plot's shades read when its legend is hidden (by plot: output, disturbance, effort).
const SHADES: [&str; 3] = [
    "",
    "a run's colour its estimate, darker its true lumped b, lighter the load",
    "a run's colour darkened its applied u, lightened its command where the limit cut it",
];

/// A blueprint id: a UUID's text and bytes, derived from the recording id and a counter, so
/// the same scenario's recording has the same layout ids.
fn blueprint_uuid(seed: &str, k: u64) -> (String, [u8; 16]) {
    let h = ngpc_scenario::fnv1a(seed.as_bytes());
    let mix = |mut z: u64| {
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    };
    let (a, b) = (
        mix(h ^ k.wrapping_mul(0x9e37_79b9_7f4a_7c15)),
        mix(h.wrapping_add(k) ^ 0x5555),
    );
    let mut bytes = [0u8; 16];
    bytes[..8].copy_from_slice(&a.to_be_bytes());
    bytes[8..].copy_from_slice(&b.to_be_bytes());
    bytes[6] = (bytes[6] & 0x0f) | 0x40; // version 4
    bytes[8] = (bytes[8] & 0x3f) | 0x80; // RFC 4122 variant
    let hex: String = bytes.iter().map(|b| format!("{b:02x}")).collect();
    let text = format!(
        "{}-{}-{}-{}-{}",
        &hex[..8],
        &hex[8..12],
        &hex[12..16],
        &hex[16..20],
        &hex[20..]
    );
    (text, bytes)
}

/// A blueprint being written: its stream and the counter of its ids.
struct Layout {
    bp: RecordingStream,
    seed: String,
    next: u64,
}

impl Layout {
    fn id(&mut self) -> (String, [u8; 16]) {
        self.next += 1;
        blueprint_uuid(&self.seed, self.next)
    }

    /// Logs a view of `class` named `name` showing `contents` under `origin`: its path.
    fn view(
        &mut self,
        class: &str,
        name: &str,
        origin: &str,
        contents: Vec<String>,
    ) -> anyhow::Result<String> {
        let path = format!("view/{}", self.id().0);
        self.bp.log(
            format!("{path}/ViewContents"),
            &ViewContents::new(contents.into_iter().map(|q| QueryExpression(q.into()))),
        )?;
        self.bp.log(
            path.as_str(),
            &ViewBlueprint::new(ViewClass(class.into()))
                .with_display_name(name)
                .with_space_origin(origin),
        )?;
        Ok(path)
    }

    /// The three plots, each with its legend in its corner (and the disturbance plot's
    /// range): their paths.
    fn plots(
        &mut self,
        runs: &[RunDesc],
        extents: &Extents,
        naming: &Naming,
    ) -> anyhow::Result<Vec<String>> {
        let corners = extents.legend_corners();
        let mut paths = Vec::new();
        for (k, (title, signals)) in plots(naming).into_iter().enumerate() {
            let contents: Vec<String> = runs
                .iter()
                .flat_map(|r| {
                    signals
                        .iter()
                        .filter(move |s| s.present(&r.info) && extents.draws(**s, r, &runs[0]))
                        .filter_map(|s| entity_path(r, *s, naming))
                        .map(|p| format!("+ /{p}"))
                })
                .collect();
            // A legend longer than [`LEGEND_MAX_ENTRIES`] covers a quarter of a plot (and is cut
            // off): below the first plot, which names the runs, a long one is hidden and the
            // title says how the shades read.
            let legend = k == 0 || contents.len() <= LEGEND_MAX_ENTRIES;
            let title = if legend {
                title
            } else {
                format!("{title}: {}", SHADES[k])
            };
            let path = self.view("TimeSeries", &title, "/", contents)?;
            let corner = match corners[k] {
                Corner::LeftTop => Corner2D::LeftTop,
                Corner::RightTop => Corner2D::RightTop,
                Corner::LeftBottom => Corner2D::LeftBottom,
                Corner::RightBottom => Corner2D::RightBottom,
            };
            self.bp.log(
                format!("{path}/PlotLegend"),
                &PlotLegend::new().with_corner(corner).with_visible(legend),
            )?;
            if k == 1
                && let Some((lo, hi)) = extents.disturbance_range()
            {
                self.bp.log(
                    format!("{path}/ScalarAxis"),
                    &ScalarAxis::new().with_range(rerun::components::Range1D::new(lo, hi)),
                )?;
            }
            paths.push(path);
        }
        Ok(paths)
    }

    /// The containers: the 3D view (if there is one) beside a column of the plots, the panels
    /// collapsed.
    fn arrange(&mut self, view3d: Option<&str>, plot_paths: &[String]) -> anyhow::Result<()> {
        let column = self.id();
        let column_path = format!("container/{}", column.0);
        self.bp.log(
            column_path.as_str(),
            &ContainerBlueprint::new(ContainerKind::Vertical).with_contents(
                plot_paths
                    .iter()
                    .map(|p| IncludedContent(p.as_str().into())),
            ),
        )?;
        let root = self.id();
        let row = match view3d {
            Some(view3d) => ContainerBlueprint::new(ContainerKind::Horizontal)
                .with_contents([
                    IncludedContent(view3d.into()),
                    IncludedContent(column_path.as_str().into()),
                ])
                .with_col_shares([ColumnShare(1.0.into()), ColumnShare(2.0.into())]),
            None => ContainerBlueprint::new(ContainerKind::Horizontal)
                .with_contents([IncludedContent(column_path.as_str().into())]),
        };
        self.bp.log(format!("container/{}", root.0), &row)?;
        self.bp.log(
            "viewport",
            &ViewportBlueprint::new()
                .with_root_container(RootContainer(
                    rerun::external::re_sdk_types::datatypes::Uuid { bytes: root.1 },
                ))
                .with_auto_views(AutoViews(false.into())),
        )?;
        // The plots get the room: the selection panel and the time panel start collapsed (one
        // click opens them; the collapsed time panel keeps its play controls).
        for panel in ["selection_panel", "time_panel"] {
            self.bp.log(
                panel,
                &PanelBlueprint::new()
                    .with_state(rerun::blueprint::components::PanelState::Collapsed),
            )?;
        }
        Ok(())
    }
}

/// A blueprint for `rec`: a layout to build (by `build`), then sent as the recording's active
/// and default blueprint.
fn with_layout(
    rec: &RecordingStream,
    build: impl FnOnce(&mut Layout) -> anyhow::Result<()>,
) -> anyhow::Result<()> {
    let seed = rec
        .store_info()
        .map(|i| i.store_id.recording_id().to_string())
        .unwrap_or_default();
    let (bp, storage) = RecordingStreamBuilder::new(APP_ID)
        .recording_id(format!("{seed}-blueprint"))
        .blueprint()
        .memory()?;
    bp.set_time_sequence("blueprint", 0);
    let mut layout = Layout { bp, seed, next: 0 };
    build(&mut layout)?;
    layout.bp.flush_blocking()?;
    let msgs = storage.take();
    let blueprint_id = msgs
        .first()
        .map(|m| m.store_id().clone())
        .ok_or_else(|| anyhow::anyhow!("the blueprint stream is empty"))?;
    rec.send_blueprint(
        msgs,
        rerun::external::re_log_types::BlueprintActivationCommand {
            blueprint_id,
            make_active: true,
            make_default: true,
        },
    );
    Ok(())
}

/// The layout, logged to a blueprint store of its own and sent through `rec`: the 3D view
/// (where `scene`: a carriage on a rail) beside three linked plots (the output with its
/// reference; the disturbance estimate with its truths; the control effort), named as
/// `naming` names the signals, each plot's legend in the corner its data crosses least, the
/// disturbance plot's range on its steady state. Written with the blueprint archetypes
/// (rerun 0.36's `TimeSeriesView` has no setter for a legend or an axis).
pub fn send_blueprint(
    rec: &RecordingStream,
    runs: &[RunDesc],
    extents: &Extents,
    naming: &Naming,
    scene: bool,
) -> anyhow::Result<()> {
    with_layout(rec, |layout| {
        let plot_paths = layout.plots(runs, extents, naming)?;
        let view3d = if scene {
            Some(layout.view("3D", "slider", "/world", vec!["$origin/**".into()])?)
        } else {
            None
        };
        layout.arrange(view3d.as_deref(), &plot_paths)?;
        Ok(())
    })
}

/// An arm recording's layout: the 3D view of every run's arm beside one row per joint of
/// three plots — the joint's position with its reference, its effort, its disturbance
/// estimate with the true disturbance — each plot showing every run (`bases`:
/// `<plant>/<controller>`), written as [`send_blueprint`] writes the slider's.
pub fn send_arm_blueprint(
    rec: &RecordingStream,
    joints: &[(String, String, String)],
    bases: &[String],
) -> anyhow::Result<()> {
    with_layout(rec, |layout| {
        let mut rows = Vec::new();
        for (joint, pos_unit, effort_unit) in joints {
            let mut cells = Vec::new();
            for (title, signals) in [
                (
                    format!("{joint}: q and y_d [{pos_unit}]"),
                    &["q", "q_ref"][..],
                ),
                (format!("{joint}: tau [{effort_unit}]"), &["tau"][..]),
                (
                    format!("{joint}: d^ and true d [{effort_unit}]"),
                    &["d_hat", "d_true"][..],
                ),
            ] {
                let contents = bases
                    .iter()
                    .flat_map(|b| signals.iter().map(move |s| format!("+ /{b}/{joint}/{s}")))
                    .collect();
                let path = layout.view("TimeSeries", &title, "/", contents)?;
                // The run names once per row, on its position plot (a legend on every plot of a
                // seven-joint arm would cover the data).
                let first = cells.is_empty();
                layout.bp.log(
                    format!("{path}/PlotLegend"),
                    &PlotLegend::new()
                        .with_corner(Corner2D::RightBottom)
                        .with_visible(first),
                )?;
                cells.push(path);
            }
            let row = layout.id();
            let row_path = format!("container/{}", row.0);
            layout.bp.log(
                row_path.as_str(),
                &ContainerBlueprint::new(ContainerKind::Horizontal)
                    .with_contents(cells.iter().map(|p| IncludedContent(p.as_str().into()))),
            )?;
            rows.push(row_path);
        }
        let view3d = layout.view("3D", "arm", "/world", vec!["$origin/**".into()])?;
        layout.arrange(Some(&view3d), &rows)?;
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blueprint_ids_are_version_4_uuids_whose_text_spells_their_bytes() {
        let (text, bytes) = blueprint_uuid("default-0123", 1);
        // The 8-4-4-4-12 form of the bytes, read back independently of how it was written.
        let groups: Vec<&str> = text.split('-').collect();
        assert_eq!(
            groups.iter().map(|g| g.len()).collect::<Vec<_>>(),
            [8, 4, 4, 4, 12]
        );
        let hex = groups.concat();
        let parsed: Vec<u8> = (0..16)
            .map(|i| u8::from_str_radix(&hex[2 * i..2 * i + 2], 16).unwrap())
            .collect();
        assert_eq!(parsed, bytes);
        assert_eq!(bytes[6] >> 4, 4, "version 4");
        assert_eq!(bytes[8] >> 6, 0b10, "RFC 4122 variant");
        // Distinct for another counter or another recording.
        assert_ne!(blueprint_uuid("default-0123", 2).0, text);
        assert_ne!(blueprint_uuid("other-0123", 1).0, text);
    }
}
