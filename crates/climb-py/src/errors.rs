//! Python exceptions: `climb.Error` and one subclass per error family of the library, with the
//! CLI's messages; the Ctrl-C bridge that turns Python's signal check into the library's
//! cancel flag.

use pyo3::create_exception;
use pyo3::exceptions::{PyException, PyKeyError, PyKeyboardInterrupt, PyValueError};
use pyo3::prelude::*;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

create_exception!(
    climb,
    Error,
    PyException,
    "Base class of every error the workbench raises."
);
create_exception!(
    climb,
    SceneError,
    Error,
    "A scene or trajectory that cannot be used (file, place and value in the message)."
);
create_exception!(
    climb,
    ModelError,
    Error,
    "A URDF that cannot be loaded, or a kinematics query the model cannot answer."
);
create_exception!(
    climb,
    RobotError,
    Error,
    "A model that is not a climbing robot, or a stance that cannot be solved."
);
create_exception!(
    climb,
    WallError,
    Error,
    "A wall generator's arguments that make no wall."
);
create_exception!(
    climb,
    PlanError,
    Error,
    "A planner input that cannot be used (statics, hold detection, planning)."
);
create_exception!(
    climb,
    NoPlan,
    Error,
    "The planner found no route or no stance sequence on this wall (the CLI's exit 1)."
);
create_exception!(
    climb,
    SimError,
    Error,
    "The simulator cannot be built from its inputs, or the simulation blew up."
);
create_exception!(
    climb,
    RenderError,
    Error,
    "No graphics adapter, or a frame that cannot be rendered."
);
create_exception!(
    climb,
    OutputError,
    Error,
    "An output that cannot be encoded or written (files, video, plots)."
);

/// Add the exception classes to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("Error", py.get_type::<Error>())?;
    m.add("SceneError", py.get_type::<SceneError>())?;
    m.add("ModelError", py.get_type::<ModelError>())?;
    m.add("RobotError", py.get_type::<RobotError>())?;
    m.add("WallError", py.get_type::<WallError>())?;
    m.add("PlanError", py.get_type::<PlanError>())?;
    m.add("NoPlan", py.get_type::<NoPlan>())?;
    m.add("SimError", py.get_type::<SimError>())?;
    m.add("RenderError", py.get_type::<RenderError>())?;
    m.add("OutputError", py.get_type::<OutputError>())?;
    Ok(())
}

/// The message the CLI prints for an error: the error and each of its sources joined by ": "
/// (what `anyhow` prints for `{:#}`).
pub fn chain(e: &dyn std::error::Error) -> String {
    let mut s = e.to_string();
    let mut src = e.source();
    while let Some(x) = src {
        s.push_str(": ");
        s.push_str(&x.to_string());
        src = x.source();
    }
    s
}

/// A `ValueError` naming a bad argument.
pub fn value_error(msg: impl Into<String>) -> PyErr {
    PyValueError::new_err(msg.into())
}

/// A `KeyError` naming an unknown joint, limb, link or hold.
pub fn key_error(msg: impl Into<String>) -> PyErr {
    PyKeyError::new_err(msg.into())
}

/// Conversion of each crate's error into its Python exception.
pub trait ToPyErr {
    fn to_py(&self) -> PyErr;
}

impl ToPyErr for climb_scene::SceneError {
    fn to_py(&self) -> PyErr {
        match self {
            climb_scene::SceneError::Robot { .. } => RobotError::new_err(chain(self)),
            _ => SceneError::new_err(chain(self)),
        }
    }
}

impl ToPyErr for climb_model::ModelError {
    fn to_py(&self) -> PyErr {
        ModelError::new_err(chain(self))
    }
}

impl ToPyErr for climb_robot::RobotError {
    fn to_py(&self) -> PyErr {
        match self {
            climb_robot::RobotError::UnknownLimb(_) => key_error(chain(self)),
            _ => RobotError::new_err(chain(self)),
        }
    }
}

impl ToPyErr for climb_scene::walls::WallError {
    fn to_py(&self) -> PyErr {
        match self {
            climb_scene::walls::WallError::Argument { .. } => value_error(chain(self)),
            _ => WallError::new_err(chain(self)),
        }
    }
}

impl ToPyErr for climb_plan::PlanError {
    fn to_py(&self) -> PyErr {
        match self {
            climb_plan::PlanError::Argument { .. } => value_error(chain(self)),
            _ => PlanError::new_err(chain(self)),
        }
    }
}

impl ToPyErr for climb_sim::SimError {
    fn to_py(&self) -> PyErr {
        match self {
            climb_sim::SimError::Interrupted { .. } => PyKeyboardInterrupt::new_err(chain(self)),
            climb_sim::SimError::Unknown { .. } => key_error(chain(self)),
            climb_sim::SimError::NonFinite { .. } => value_error(chain(self)),
            _ => SimError::new_err(chain(self)),
        }
    }
}

impl ToPyErr for climb_render::RenderError {
    fn to_py(&self) -> PyErr {
        RenderError::new_err(chain(self))
    }
}

impl ToPyErr for climb_render::CameraError {
    fn to_py(&self) -> PyErr {
        RenderError::new_err(chain(self))
    }
}

impl ToPyErr for climb_pipeline::PipelineError {
    fn to_py(&self) -> PyErr {
        use climb_pipeline::PipelineError as P;
        match self {
            P::Scene(e) => e.to_py(),
            P::Model(e) => e.to_py(),
            P::Plan(e) => e.to_py(),
            P::Sim(e) => e.to_py(),
            P::Render(e) => e.to_py(),
            P::Robot(e) => e.to_py(),
            P::Camera { .. } | P::Kinect { .. } => RenderError::new_err(chain(self)),
            P::Report(_)
            | P::Io { .. }
            | P::Encode(_)
            | P::Video(_)
            | P::NotARunFolder { .. }
            | P::Rerun(_) => OutputError::new_err(chain(self)),
        }
    }
}

/// `result.map_err(|e| e.to_py())`.
pub trait PyResultExt<T> {
    fn py_err(self) -> PyResult<T>;
}

impl<T, E: ToPyErr> PyResultExt<T> for Result<T, E> {
    fn py_err(self) -> PyResult<T> {
        self.map_err(|e| e.to_py())
    }
}

/// How often the calling thread takes the GIL back to check for Ctrl-C while a long call runs
/// on a worker thread: short enough that Ctrl-C feels immediate, long enough to cost nothing.
const SIGNAL_POLL: Duration = Duration::from_millis(20);

/// Run `job` on a worker thread with the GIL released, checking Python's signals every
/// [`SIGNAL_POLL`] on the calling thread. On Ctrl-C (or any signal handler raising) the cancel
/// flag handed to `job` is set; the job ends at its next check (the library's
/// `SimError::Interrupted`), and the signal handler's exception (`KeyboardInterrupt`) is raised.
/// A panic inside the library becomes `climb.Error`, never a crash of the interpreter.
pub fn run_cancellable<T, F>(py: Python<'_>, job: F) -> PyResult<T>
where
    T: Send,
    F: FnOnce(climb_sim::CancelFlag) -> PyResult<T> + Send,
{
    let cancel: climb_sim::CancelFlag = Arc::new(AtomicBool::new(false));
    let flag = Arc::clone(&cancel);
    let (tx, rx) = std::sync::mpsc::channel::<()>();
    std::thread::scope(|s| {
        let handle = s.spawn(move || {
            let out = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| job(flag)));
            let _ = tx.send(());
            out
        });
        let mut interrupt: Option<PyErr> = None;
        let mut rx = rx;
        loop {
            let (done, back) = py.detach(move || {
                let r = rx.recv_timeout(SIGNAL_POLL);
                (r, rx)
            });
            rx = back;
            match done {
                Ok(()) | Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => break,
                Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {}
            }
            if interrupt.is_none()
                && let Err(e) = py.check_signals()
            {
                cancel.store(true, Ordering::Relaxed);
                interrupt = Some(e);
            }
        }
        let joined = py.detach(|| handle.join());
        let result = match joined {
            Ok(Ok(r)) => r,
            Ok(Err(p)) | Err(p) => Err(Error::new_err(format!(
                "internal error: the library panicked ({}); please report it",
                panic_text(&p)
            ))),
        };
        match interrupt {
            Some(e) => Err(e),
            None => result,
        }
    })
}

fn panic_text(p: &Box<dyn std::any::Any + Send>) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "no message".into()
    }
}
