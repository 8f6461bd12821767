//! The fabrication job: a roof panel given by its four corner heights, the sag of its
//! edges, its size and the pin bed to sample, and the tiny text format it arrives in.
//!
//! The format is one `key values...` line each, `#` starts a comment, and the job ends
//! with a line `end`:
//!
//! ```text
//! grid 6                     # squares per side of the control grid (2..=the firmware's capacity)
//! size 1.0 1.0               # width (x) and depth (y) of the panel (optional, default 1 1)
//! corners 0 0.25 0 0.25      # heights at (0,0) (W,0) (W,D) (0,D)
//! sag 0.05                   # each edge's midpoint lies this far below its corners' chord
//! pins 8                     # pin bed of pins x pins (1..=MAX_PINS, optional, default 8)
//! end
//! ```

use core::fmt;

use soapfilm_core::grid::Grid;

/// Most pins per side of the pin bed.
pub const MAX_PINS: usize = 16;
/// Fewest squares per side of the control grid.
pub const MIN_GRID: usize = 2;
/// Longest job text accepted (bytes, including the `end` line).
pub const MAX_JOB_BYTES: usize = 1024;

/// A roof panel to solve and sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RoofJob {
    /// Squares per side of the control grid: `(grid + 1)^2` control vertices.
    pub grid: usize,
    /// Width (along x) and depth (along y) of the panel.
    pub size: [f32; 2],
    /// Heights at the corners `(0, 0)`, `(W, 0)`, `(W, D)`, `(0, D)`.
    pub corners: [f32; 4],
    /// How far each edge's control polygon sags below the chord between its corners at
    /// the middle (a parabola; negative values bulge upward).
    pub sag: f32,
    /// Pins per side of the pin bed (at the centres of a `pins x pins` grid of cells).
    pub pins: usize,
}

impl RoofJob {
    /// The job compiled into the firmware, on a `grid x grid` control grid.
    pub const fn builtin(grid: usize) -> RoofJob {
        RoofJob {
            grid,
            size: [1.0, 1.0],
            corners: [0.0, 0.25, 0.0, 0.25],
            sag: 0.05,
            pins: 8,
        }
    }

    /// Control vertices of the job's mesh.
    pub const fn control_vertices(&self) -> usize {
        (self.grid + 1) * (self.grid + 1)
    }

    /// The job's `grid x grid` control grid.
    pub const fn control_grid(&self) -> Grid {
        Grid::new(self.grid, self.grid)
    }

    /// Point `k` of the boundary control loop (in the order of
    /// [`Grid::boundary_coordinates`]): the corners' heights interpolated bilinearly
    /// along each edge, less the edge's sag as a parabola, `4 sag s (1 - s)`.
    pub fn boundary_point(&self, k: usize) -> [f32; 3] {
        let g = self.control_grid();
        let (i, j) = g.boundary_coordinates(k);
        let n = self.grid as f32;
        let (x, y) = (i as f32 / n, j as f32 / n);
        let [h0, h1, h2, h3] = self.corners;
        let bilinear = (1.0 - y) * ((1.0 - x) * h0 + x * h1) + y * ((1.0 - x) * h3 + x * h2);
        let on_x_edge = j == 0 || j == self.grid;
        let on_y_edge = i == 0 || i == self.grid;
        let z = match (on_x_edge, on_y_edge) {
            (true, false) => bilinear - 4.0 * self.sag * x * (1.0 - x),
            (false, true) => bilinear - 4.0 * self.sag * y * (1.0 - y),
            _ => bilinear,
        };
        [x * self.size[0], y * self.size[1], z]
    }

    /// Parses a job in the text format of this module; `max_grid` is the largest grid the
    /// caller's storage holds. Every problem is reported with its line.
    pub fn parse(text: &str, max_grid: usize) -> Result<RoofJob, JobParseError> {
        let err = |line: usize, problem: Problem| JobParseError {
            line: line as u32,
            problem,
        };
        if text.len() > MAX_JOB_BYTES {
            return Err(err(0, Problem::TooLong));
        }
        let mut grid = None;
        let mut size = None;
        let mut corners = None;
        let mut sag = None;
        let mut pins = None;
        let mut ended = false;
        let mut last_line = 0;
        for (k, raw) in text.lines().enumerate() {
            let line = k + 1;
            last_line = line;
            let content = raw.split('#').next().unwrap_or("").trim();
            if content.is_empty() {
                continue;
            }
            if ended {
                return Err(err(line, Problem::AfterEnd));
            }
            let mut words = content.split_ascii_whitespace();
            let key = words.next().unwrap_or("");
            let key = match Key::from_word(key) {
                Some(k) => k,
                None => return Err(err(line, Problem::UnknownKey)),
            };
            let mut vals = [0.0f32; 4];
            let want = key.values();
            let mut n = 0;
            for w in words {
                if n == want {
                    return Err(err(line, Problem::WrongCount { key, want }));
                }
                let x: f32 = w
                    .parse()
                    .map_err(|_| err(line, Problem::NotANumber { key }))?;
                if !x.is_finite() {
                    return Err(err(line, Problem::NotANumber { key }));
                }
                vals[n] = x;
                n += 1;
            }
            if n != want {
                return Err(err(line, Problem::WrongCount { key, want }));
            }
            let repeated = match key {
                Key::End => {
                    ended = true;
                    false
                }
                Key::Grid => grid.replace((line, vals[0])).is_some(),
                Key::Size => size.replace([vals[0], vals[1]]).is_some(),
                Key::Corners => corners.replace(vals).is_some(),
                Key::Sag => sag.replace(vals[0]).is_some(),
                Key::Pins => pins.replace((line, vals[0])).is_some(),
            };
            if repeated {
                return Err(err(line, Problem::Repeated { key }));
            }
            match key {
                Key::Size if !(vals[0] > 0.0 && vals[1] > 0.0) => {
                    return Err(err(line, Problem::SizeNotPositive))
                }
                Key::Sag | Key::Corners if vals[..want].iter().any(|x| x.abs() > MAX_HEIGHT) => {
                    return Err(err(line, Problem::HeightTooLarge { key }))
                }
                _ => {}
            }
        }
        if !ended {
            return Err(err(last_line, Problem::NoEnd));
        }
        let (grid_line, g) = grid.ok_or(err(0, Problem::Missing { key: Key::Grid }))?;
        let corners = corners.ok_or(err(0, Problem::Missing { key: Key::Corners }))?;
        let sag = sag.ok_or(err(0, Problem::Missing { key: Key::Sag }))?;
        let grid = whole(g).filter(|&g| g >= MIN_GRID).ok_or(err(
            grid_line,
            Problem::BadGrid {
                max: max_grid as u32,
            },
        ))?;
        if grid > max_grid {
            return Err(err(
                grid_line,
                Problem::GridTooLarge {
                    grid: grid as u32,
                    max: max_grid as u32,
                },
            ));
        }
        let pins = match pins {
            None => 8,
            Some((line, p)) => whole(p)
                .filter(|&p| (1..=MAX_PINS).contains(&p))
                .ok_or(err(line, Problem::BadPins))?,
        };
        Ok(RoofJob {
            grid,
            size: size.unwrap_or([1.0, 1.0]),
            corners: [corners[0], corners[1], corners[2], corners[3]],
            sag,
            pins,
        })
    }
}

/// Largest |height| or |sag| accepted, in the panel's units.
pub const MAX_HEIGHT: f32 = 1000.0;

fn whole(x: f32) -> Option<usize> {
    if (0.0..=65536.0).contains(&x) && x == (x as usize) as f32 {
        Some(x as usize)
    } else {
        None
    }
}

/// A key of the job format.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Key {
    /// `grid N`
    Grid,
    /// `size W D`
    Size,
    /// `corners h0 h1 h2 h3`
    Corners,
    /// `sag s`
    Sag,
    /// `pins P`
    Pins,
    /// `end`
    End,
}

impl Key {
    fn from_word(w: &str) -> Option<Key> {
        Some(match w {
            "grid" => Key::Grid,
            "size" => Key::Size,
            "corners" => Key::Corners,
            "sag" => Key::Sag,
            "pins" => Key::Pins,
            "end" => Key::End,
            _ => return None,
        })
    }
    fn values(self) -> usize {
        match self {
            Key::Grid | Key::Sag | Key::Pins => 1,
            Key::Size => 2,
            Key::Corners => 4,
            Key::End => 0,
        }
    }
    /// The key as written in a job.
    pub fn name(self) -> &'static str {
        match self {
            Key::Grid => "grid",
            Key::Size => "size",
            Key::Corners => "corners",
            Key::Sag => "sag",
            Key::Pins => "pins",
            Key::End => "end",
        }
    }
}

/// What is wrong with a job.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Problem {
    /// The text is longer than [`MAX_JOB_BYTES`].
    TooLong,
    /// A line starts with a word that is not a key.
    UnknownKey,
    /// A key has the wrong number of values.
    WrongCount {
        /// The key.
        key: Key,
        /// Values it takes.
        want: usize,
    },
    /// A value is not a finite number.
    NotANumber {
        /// The key.
        key: Key,
    },
    /// A key appears twice.
    Repeated {
        /// The key.
        key: Key,
    },
    /// A required key is missing.
    Missing {
        /// The key.
        key: Key,
    },
    /// Something follows the `end` line.
    AfterEnd,
    /// The text has no `end` line.
    NoEnd,
    /// `grid` is not a whole number of at least [`MIN_GRID`].
    BadGrid {
        /// The firmware's capacity.
        max: u32,
    },
    /// `grid` exceeds the storage compiled into the firmware.
    GridTooLarge {
        /// Grid asked for.
        grid: u32,
        /// The firmware's capacity.
        max: u32,
    },
    /// `pins` is not a whole number in `1..=MAX_PINS`.
    BadPins,
    /// A size is zero or negative.
    SizeNotPositive,
    /// A height or sag exceeds [`MAX_HEIGHT`] in magnitude.
    HeightTooLarge {
        /// The key.
        key: Key,
    },
}

/// A rejected job: the line (1-based; 0 for the job as a whole) and the problem.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct JobParseError {
    /// Line number (0: the whole job).
    pub line: u32,
    /// What is wrong.
    pub problem: Problem,
}

impl fmt::Display for JobParseError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.line > 0 {
            write!(f, "job line {}: ", self.line)?;
        } else {
            write!(f, "job: ")?;
        }
        match self.problem {
            Problem::TooLong => write!(f, "longer than {MAX_JOB_BYTES} bytes"),
            Problem::UnknownKey => write!(
                f,
                "unknown key (expected grid, size, corners, sag, pins or end)"
            ),
            Problem::WrongCount { key, want } => {
                write!(f, "`{}` takes {} value(s)", key.name(), want)
            }
            Problem::NotANumber { key } => {
                write!(
                    f,
                    "`{}` has a value that is not a finite number",
                    key.name()
                )
            }
            Problem::Repeated { key } => write!(f, "`{}` given twice", key.name()),
            Problem::Missing { key } => write!(f, "`{}` is missing", key.name()),
            Problem::AfterEnd => write!(f, "text after the `end` line"),
            Problem::NoEnd => write!(f, "no `end` line (the job is incomplete)"),
            Problem::BadGrid { max } => {
                write!(f, "`grid` must be a whole number in {MIN_GRID}..={max}")
            }
            Problem::GridTooLarge { grid, max } => write!(
                f,
                "grid {grid} exceeds this firmware's storage (at most grid {max})"
            ),
            Problem::BadPins => write!(f, "`pins` must be a whole number in 1..={MAX_PINS}"),
            Problem::SizeNotPositive => write!(f, "`size` must be positive"),
            Problem::HeightTooLarge { key } => {
                write!(f, "`{}` exceeds {MAX_HEIGHT} in magnitude", key.name())
            }
        }
    }
}
