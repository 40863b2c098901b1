//! The thesis' desired and initial features of the scenarios that reproduce one of its tables
//! (the values the README's scenario table lists), shown beside ours in a run's report.

/// The thesis' numbers for one scenario: features `[xg, yg, a, alpha (deg), sx, sy]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThesisRow {
    /// The thesis table the scenario reproduces.
    pub table: &'static str,
    /// Desired features.
    pub desired: [f64; 6],
    /// Initial features.
    pub initial: [f64; 6],
    /// What the initial view is (the occlusion scenario's is the occluded one).
    pub note: &'static str,
}

const TASK1: ThesisRow = ThesisRow {
    table: "Table 5-1 (task 1)",
    desired: [0.0, 0.0, 22800.0, 45.0, 0.1, 0.0],
    initial: [-278.4, -199.6, 5250.0, 0.0, 0.1187, 0.1655],
    note: "",
};

/// The thesis' row for a built-in scenario's name, if it reproduces a table. The variants of
/// task 1 (`robustness`, `dark`, `speckles`, `uneven`) start from task 1's pose.
pub fn thesis_row(scenario: &str) -> Option<ThesisRow> {
    Some(match scenario {
        "task1" | "robustness" | "dark" | "speckles" | "uneven" => TASK1,
        "task2" => ThesisRow {
            table: "Table 5-1 (task 2)",
            desired: [0.0, 0.0, 22800.0, 45.0, 0.1, 0.0],
            initial: [-256.2, -181.2, 7515.0, -20.0, 0.2335, 0.3849],
            note: "",
        },
        "task3" => ThesisRow {
            table: "Table 5-2 (task 3)",
            desired: [0.0, 0.0, 3000.0, 0.0, 0.1, 0.0],
            initial: [-202.1, -120.9, 1250.0, 0.0, 0.09186, 0.001379],
            note: "",
        },
        "task4" => ThesisRow {
            table: "Table 5-3 (task 4)",
            desired: [0.0, 0.0, 6000.0, 0.0, 0.097, 0.006],
            initial: [-238.5, -143.1, 3299.0, 0.0, 0.1129, -0.003],
            note: "",
        },
        "occlusion" => ThesisRow {
            table: "Table 5-4 (occlusion)",
            desired: [0.0, 0.0, 28800.0, 45.0, 0.1, 0.0],
            initial: [-211.8, -189.0, 8990.0, -4.0, 0.0978, 0.0061],
            note: "the thesis' initial view is the occluded one",
        },
        _ => return None,
    })
}
