//! [`AntMazeError`]: the error type of the simulated AntMaze world (the maze
//! map and the ant's start state).

/// Errors of the simulated AntMaze world.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum AntMazeError {
    /// A maze text file is malformed.
    #[error("maze text line {line}: {message}")]
    MazeParse {
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// A cell outside the map or inside a wall was used as a free cell.
    #[error("cell ({row}, {col}) is not a free cell of the maze")]
    NotFree {
        /// Row index.
        row: usize,
        /// Column index.
        col: usize,
    },
    /// A start state that is not the standing ant at its xy (every rollout
    /// starts standing; see `antmaze::execute`).
    #[error(
        "start state number {index} is {value}, the standing ant at its xy has {standing}: only standing starts can be simulated"
    )]
    UnsupportedStart {
        /// Index into the 29-number observation.
        index: usize,
        /// The start state's value.
        value: f64,
        /// The standing ant's value.
        standing: f64,
    },
}

/// Result alias of the AntMaze subsystem.
pub type Result<T> = std::result::Result<T, AntMazeError>;
