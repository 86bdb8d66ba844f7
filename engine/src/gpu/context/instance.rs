//! The loader, the instance and the validation messenger.

use std::ffi::{c_char, CStr};

use ash::{ext, vk};

use super::{GpuError, VkResultExt};
use crate::gpu::canary::{debug_callback, Canary};

const VALIDATION_LAYER: &CStr = c"VK_LAYER_KHRONOS_validation";

/// A name from one of Vulkan's fixed-size, NUL-terminated `char` arrays (layer, extension and
/// device names), read up to its NUL or, should a driver leave none, to the array's end.
pub(super) fn cstr_array(raw: &[c_char]) -> String {
    let bytes: Vec<u8> = raw.iter().take_while(|&&c| c != 0).map(|&c| c as u8).collect();
    String::from_utf8_lossy(&bytes).into_owned()
}

pub(super) fn load_entry() -> Result<ash::Entry, GpuError> {
    // SAFETY: loads the system's Vulkan loader; the entry points it returns stay valid while the
    // `Entry` lives, and it lives as long as the context.
    unsafe { ash::Entry::load() }.map_err(|e| GpuError::Loader(e.to_string()))
}

/// `extra_extensions`: instance extensions a caller needs besides debug utils (window surfaces).
pub(super) fn create_instance(
    entry: &ash::Entry,
    validation: bool,
    canary: &Canary,
    extra_extensions: &[*const c_char],
) -> Result<(ash::Instance, bool), GpuError> {
    // SAFETY: the entry's loader is loaded; enumeration only writes into Rust-owned memory, and the
    // instance create info outlives `create_instance`.
    unsafe {
        let layers =
            entry.enumerate_instance_layer_properties().vk("vkEnumerateInstanceLayerProperties")?;
        let has_validation = layers
            .iter()
            .any(|l| cstr_array(&l.layer_name).as_bytes() == VALIDATION_LAYER.to_bytes());
        if validation && !has_validation {
            return Err(GpuError::NoValidationLayer);
        }
        let inst_exts = entry
            .enumerate_instance_extension_properties(None)
            .vk("vkEnumerateInstanceExtensionProperties")?;
        let has_debug_utils = inst_exts
            .iter()
            .any(|e| cstr_array(&e.extension_name).as_bytes() == ext::debug_utils::NAME.to_bytes());

        let app = vk::ApplicationInfo::default()
            .application_name(c"shadel")
            .engine_name(c"shadel")
            .api_version(vk::API_VERSION_1_3);
        let layer_ptrs: Vec<*const c_char> =
            if validation { vec![VALIDATION_LAYER.as_ptr()] } else { vec![] };
        let mut ext_ptrs: Vec<*const c_char> =
            if has_debug_utils { vec![ext::debug_utils::NAME.as_ptr()] } else { vec![] };
        ext_ptrs.extend_from_slice(extra_extensions);
        let enables = [vk::ValidationFeatureEnableEXT::SYNCHRONIZATION_VALIDATION];
        let mut vfeatures =
            vk::ValidationFeaturesEXT::default().enabled_validation_features(&enables);
        let mut messenger_info = messenger_info(canary);
        let mut info = vk::InstanceCreateInfo::default()
            .application_info(&app)
            .enabled_layer_names(&layer_ptrs)
            .enabled_extension_names(&ext_ptrs);
        if validation {
            // Chained so that instance creation itself is validated too.
            info = info.push_next(&mut vfeatures).push_next(&mut messenger_info);
        }
        let instance = entry.create_instance(&info, None).vk("vkCreateInstance")?;
        Ok((instance, has_debug_utils))
    }
}

pub(super) fn messenger_info(canary: &Canary) -> vk::DebugUtilsMessengerCreateInfoEXT<'static> {
    vk::DebugUtilsMessengerCreateInfoEXT::default()
        .message_severity(
            vk::DebugUtilsMessageSeverityFlagsEXT::WARNING
                | vk::DebugUtilsMessageSeverityFlagsEXT::ERROR
                | vk::DebugUtilsMessageSeverityFlagsEXT::INFO,
        )
        .message_type(
            vk::DebugUtilsMessageTypeFlagsEXT::GENERAL
                | vk::DebugUtilsMessageTypeFlagsEXT::VALIDATION
                | vk::DebugUtilsMessageTypeFlagsEXT::PERFORMANCE,
        )
        .pfn_user_callback(Some(debug_callback))
        .user_data(canary.as_user_data())
}

/// Destroys an instance on drop unless defused (for early returns during creation).
pub(super) struct InstanceGuard(Option<ash::Instance>);
pub(super) fn scopeguard(i: ash::Instance) -> InstanceGuard {
    InstanceGuard(Some(i))
}
impl InstanceGuard {
    pub(super) fn defuse(mut self) {
        self.0 = None;
    }
}
impl Drop for InstanceGuard {
    fn drop(&mut self) {
        if let Some(i) = self.0.take() {
            // SAFETY: the object was created by this owner on a live device (or instance) and is
            // destroyed once, after the work that used it completed (submissions are waited on).
            unsafe { i.destroy_instance(None) };
        }
    }
}
