//! `docs/cli.md`: every subcommand and flag of `shadel`, written from clap's own definitions
//! (`shadel cli-reference`), so the reference cannot drift from the code; a test compares the
//! committed file with what the binary prints.

use std::fmt::Write as _;

/// One table cell: the text on one line, pipes escaped.
fn cell(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ").replace('|', "\\|")
}

/// The whole reference, as Markdown.
pub fn markdown(cli: &clap::Command) -> String {
    let mut out = String::new();
    let name = cli.get_name().to_string();
    let _ = writeln!(out, "# `{name}` command-line reference\n");
    let _ = writeln!(
        out,
        "Generated from the tool's own flag definitions by `{name} cli-reference > docs/cli.md`;"
    );
    let _ = writeln!(
        out,
        "`tools/tests/cli.rs` fails when this file and the code disagree. Every render option"
    );
    let _ = writeln!(out, "here is also a key of a bench suite's `[[method]]` (`--lod-bias` is `lod_bias`) and of the");
    let _ = writeln!(
        out,
        "viewer's `--at FRAME:KEY=VALUE`. A boolean flag alone means true (`--trilinear`); give"
    );
    let _ = writeln!(out, "the value with `=` (`--fallback=false`).\n");
    for global in cli.get_arguments().filter(|a| a.is_global_set()) {
        let _ = writeln!(
            out,
            "Global: `--{}`: {}\n",
            global.get_long().unwrap_or_default(),
            cell(&global.get_help().map(|h| h.to_string()).unwrap_or_default())
        );
    }
    for sub in cli.get_subcommands().filter(|s| !s.is_hide_set()) {
        let mut sub = sub.clone();
        let _ = writeln!(out, "## `{name} {}`\n", sub.get_name());
        if let Some(about) = sub.get_long_about().or(sub.get_about()) {
            let _ = writeln!(out, "{}\n", about.to_string().trim());
        }
        let usage = sub.render_usage().to_string();
        let _ = writeln!(
            out,
            "```text\n{}\n```\n",
            usage
                .trim()
                .trim_start_matches("Usage: ")
                .replace(sub.get_name(), &format!("{name} {}", sub.get_name()))
        );
        let args: Vec<&clap::Arg> =
            sub.get_arguments().filter(|a| !a.is_hide_set() && a.get_id() != "help").collect();
        if args.is_empty() {
            continue;
        }
        let _ = writeln!(out, "| argument | value | default | meaning |\n|---|---|---|---|");
        for a in args {
            let flag = match (a.get_long(), a.get_short()) {
                (Some(l), Some(s)) => format!("`-{s}`, `--{l}`"),
                (Some(l), None) => format!("`--{l}`"),
                (None, Some(s)) => format!("`-{s}`"),
                (None, None) => format!(
                    "`{}`",
                    a.get_value_names()
                        .and_then(|v| v.first())
                        .map_or_else(|| a.get_id().to_string().to_uppercase(), |v| v.to_string())
                ),
            };
            let values: Vec<String> = a
                .get_possible_values()
                .iter()
                .filter(|p| !p.is_hide_set())
                .map(|p| p.get_name().to_string())
                .collect();
            let takes = a.get_num_args().is_some_and(|n| n.takes_values())
                && !matches!(a.get_action(), clap::ArgAction::SetTrue | clap::ArgAction::Count);
            let value = if !values.is_empty() {
                values.join(" | ")
            } else if takes {
                a.get_value_names()
                    .map(|v| v.iter().map(|s| s.to_string()).collect::<Vec<_>>().join(" "))
                    .unwrap_or_else(|| a.get_id().to_string().to_uppercase())
            } else {
                String::new()
            };
            let default = a
                .get_default_values()
                .iter()
                .map(|v| v.to_string_lossy().into_owned())
                .collect::<Vec<_>>()
                .join(", ");
            let help =
                a.get_long_help().or(a.get_help()).map(|h| h.to_string()).unwrap_or_default();
            let _ = writeln!(
                out,
                "| {flag} | {} | {} | {} |",
                cell(&value),
                cell(&default),
                cell(&help)
            );
        }
        out.push('\n');
    }
    out
}
