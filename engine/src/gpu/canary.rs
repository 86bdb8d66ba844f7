//! The validation "canary": a debug-messenger sink that records every warning and error the
//! validation layers report, so a test can fail on any of them.

use std::sync::{Arc, Mutex};

use ash::vk;

/// Collected validation messages (warnings and errors). Cheap to clone; all clones share one list.
#[derive(Clone, Default)]
pub struct Canary(Arc<Mutex<Vec<String>>>);

impl Canary {
    /// Every message recorded so far.
    pub fn messages(&self) -> Vec<String> {
        self.0.lock().unwrap().clone()
    }

    /// Removes and returns the recorded messages.
    pub fn take(&self) -> Vec<String> {
        std::mem::take(&mut *self.0.lock().unwrap())
    }

    /// An error listing every recorded message, if there is any.
    pub fn check(&self) -> Result<(), super::GpuError> {
        let m = self.messages();
        if m.is_empty() {
            Ok(())
        } else {
            Err(super::GpuError::Invalid(format!(
                "{} validation message(s):\n{}",
                m.len(),
                m.join("\n")
            )))
        }
    }

    /// Panics with every recorded message if there is any (for tests).
    pub fn assert_clean(&self) {
        if let Err(e) = self.check() {
            panic!("{e}");
        }
    }

    /// The raw pointer handed to the messenger as user data; valid while `self` lives.
    pub(crate) fn as_user_data(&self) -> *mut std::ffi::c_void {
        Arc::as_ptr(&self.0) as *mut std::ffi::c_void
    }
}

/// Debug-messenger callback: records warnings and errors into the canary behind `user_data`.
pub(crate) unsafe extern "system" fn debug_callback(
    severity: vk::DebugUtilsMessageSeverityFlagsEXT,
    kind: vk::DebugUtilsMessageTypeFlagsEXT,
    data: *const vk::DebugUtilsMessengerCallbackDataEXT<'_>,
    user_data: *mut std::ffi::c_void,
) -> vk::Bool32 {
    let text = if data.is_null() || (*data).p_message.is_null() {
        String::from("<no message>")
    } else {
        std::ffi::CStr::from_ptr((*data).p_message).to_string_lossy().into_owned()
    };
    let important = severity.intersects(
        vk::DebugUtilsMessageSeverityFlagsEXT::WARNING
            | vk::DebugUtilsMessageSeverityFlagsEXT::ERROR,
    );
    if important && !user_data.is_null() {
        log::error!("vulkan {severity:?} {kind:?}: {text}");
        let list = &*(user_data as *const Mutex<Vec<String>>);
        if let Ok(mut l) = list.lock() {
            l.push(format!("[{severity:?}] {text}"));
        }
    } else {
        log::debug!("vulkan {severity:?}: {text}");
    }
    vk::FALSE
}
