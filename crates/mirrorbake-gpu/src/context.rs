//! The wgpu instance, adapter, device and queue, chosen the way wgpu's own tests choose them:
//! `WGPU_BACKEND` (a comma list such as `vulkan,gl`) picks the backends, default Vulkan + GL;
//! `WGPU_ADAPTER_NAME` (a case-insensitive substring such as `llvmpipe`) picks the adapter,
//! otherwise the default adapter for `WGPU_POWER_PREF`. Validation errors and device loss are
//! captured into slots and surfaced as [`GpuError`]s instead of wgpu's default panic.

use crate::error::GpuError;
use std::sync::{Arc, Mutex};

/// The backends used when `WGPU_BACKEND` is not set.
pub const DEFAULT_BACKENDS: wgpu::Backends = wgpu::Backends::VULKAN.union(wgpu::Backends::GL);

/// An open device with its error slots. Clones share the device (a bake thread beside the
/// viewer's frames).
#[derive(Clone)]
pub struct GpuContext {
    pub instance: wgpu::Instance,
    pub adapter: wgpu::Adapter,
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    /// The first uncaptured validation/out-of-memory error since the last [`GpuContext::check`].
    errors: Arc<Mutex<Option<String>>>,
    /// Set by the device-lost callback.
    lost: Arc<Mutex<Option<String>>>,
}

/// The backends `WGPU_BACKEND` asks for, or [`DEFAULT_BACKENDS`].
pub fn backends_from_env() -> wgpu::Backends {
    wgpu::Backends::from_env().unwrap_or(DEFAULT_BACKENDS)
}

/// Keeps Mesa's implicit Vulkan layer `VK_LAYER_MESA_device_select` from printing
/// `error: XDG_RUNTIME_DIR is invalid or not set in the environment.` (twice, from
/// `vkEnumeratePhysicalDevices`) where no Wayland compositor can exist: the layer calls
/// `wl_display_connect` to find the GPU that drives the compositor, and libwayland-client logs
/// that line when it cannot even look for one. Nothing failed, so nothing should say `error:`.
///
/// Only then, and only when nobody asked for the layer's choice (`MESA_VK_DEVICE_SELECT`,
/// `DRI_PRIME`), the layer is disabled with its own switch `NODEVICE_SELECT=1`. It only reorders
/// physical devices; mirrorbake picks its adapter itself (`WGPU_ADAPTER_NAME`, the power
/// preference). Every other message of the driver stack still reaches stderr.
fn quiet_device_select_probe() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let set = |name: &str| std::env::var_os(name).is_some_and(|v| !v.is_empty());
        let runtime_dir_usable = std::env::var_os("XDG_RUNTIME_DIR").is_some_and(|d| std::path::Path::new(&d).is_dir());
        let wayland_possible = set("WAYLAND_DISPLAY") || runtime_dir_usable;
        let layer_asked_for = set("MESA_VK_DEVICE_SELECT") || set("DRI_PRIME") || std::env::var_os("NODEVICE_SELECT").is_some();
        if cfg!(target_os = "linux") && !wayland_possible && !layer_asked_for {
            // Before the Vulkan loader reads its environment (at instance creation)
            std::env::set_var("NODEVICE_SELECT", "1");
        }
    });
}

/// A new instance over [`backends_from_env`], with `display` for windowed use (GL needs it).
pub fn create_instance(display: Option<Box<dyn wgpu::wgt::WgpuHasDisplayHandle>>) -> wgpu::Instance {
    quiet_device_select_probe();
    let mut desc = match display {
        Some(display) => wgpu::InstanceDescriptor::new_with_display_handle(display),
        None => wgpu::InstanceDescriptor::new_without_display_handle(),
    }
    .with_env();
    desc.backends = backends_from_env();
    wgpu::Instance::new(desc)
}

/// Picks the adapter: by `WGPU_ADAPTER_NAME` if set (an error listing the adapters if none
/// matches, where wgpu's helper would panic), else the default one for `WGPU_POWER_PREF`.
///
/// # Errors
/// [`GpuError::AdapterNotFound`] or [`GpuError::NoAdapter`].
pub async fn select_adapter(instance: &wgpu::Instance, surface: Option<&wgpu::Surface<'_>>) -> Result<wgpu::Adapter, GpuError> {
    let backends = backends_from_env();
    if let Ok(wanted) = std::env::var("WGPU_ADAPTER_NAME") {
        let wanted_lc = wanted.to_lowercase();
        let adapters = instance.enumerate_adapters(backends).await;
        let mut names = Vec::new();
        for adapter in adapters {
            let info = adapter.get_info();
            if surface.is_some_and(|s| !adapter.is_surface_supported(s)) {
                names.push(format!("{} ({:?}, cannot present)", info.name, info.backend));
                continue;
            }
            if info.name.to_lowercase().contains(&wanted_lc) {
                return Ok(adapter);
            }
            names.push(format!("{} ({:?})", info.name, info.backend));
        }
        let available = if names.is_empty() { "none".to_string() } else { names.join(", ") };
        return Err(GpuError::AdapterNotFound { wanted, available });
    }
    instance
        .request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::from_env().unwrap_or_default(),
            compatible_surface: surface,
            ..Default::default()
        })
        .await
        .map_err(|e| GpuError::NoAdapter {
            backends: format!("{backends:?}"),
            hint: format!("{e}; install a driver (e.g. Mesa's lavapipe: apt-get install mesa-vulkan-drivers) or set WGPU_BACKEND"),
        })
}

impl GpuContext {
    /// Opens a device with no window.
    ///
    /// # Errors
    /// No adapter, or the device could not be opened.
    pub fn new_headless() -> Result<GpuContext, GpuError> {
        pollster::block_on(async {
            let instance = create_instance(None);
            let adapter = select_adapter(&instance, None).await?;
            GpuContext::open(instance, adapter).await
        })
    }

    /// Opens a device on `adapter`, asking for the adapter's own limits (large tables need a
    /// storage binding above the 128 MiB default) and 32-bit float filtering where offered.
    ///
    /// # Errors
    /// [`GpuError::RequestDevice`].
    pub async fn open(instance: wgpu::Instance, adapter: wgpu::Adapter) -> Result<GpuContext, GpuError> {
        let info = adapter.get_info();
        let optional = wgpu::Features::FLOAT32_FILTERABLE | wgpu::Features::TIMESTAMP_QUERY;
        let desc = wgpu::DeviceDescriptor {
            label: Some("mirrorbake"),
            required_features: adapter.features() & optional,
            required_limits: adapter.limits(),
            ..Default::default()
        };
        let (device, queue) = adapter
            .request_device(&desc)
            .await
            .map_err(|e| GpuError::RequestDevice { adapter: info.name.clone(), reason: e.to_string() })?;
        // Capture errors instead of wgpu's default panic
        let errors = Arc::new(Mutex::new(None::<String>));
        let slot = errors.clone();
        device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
            if let Ok(mut s) = slot.lock() {
                s.get_or_insert_with(|| e.to_string());
            }
        }));
        let lost = Arc::new(Mutex::new(None::<String>));
        let slot = lost.clone();
        device.set_device_lost_callback(move |reason, message| {
            if reason != wgpu::DeviceLostReason::Destroyed {
                if let Ok(mut s) = slot.lock() {
                    *s = Some(format!("{reason:?}: {message}"));
                }
            }
        });
        Ok(GpuContext { instance, adapter, device, queue, errors, lost })
    }

    /// "name (backend, driver driver_info, device type)".
    pub fn adapter_description(&self) -> String {
        describe(&self.adapter.get_info())
    }

    /// Whether Rgba32Float textures can be sampled with linear filtering.
    pub fn float32_filterable(&self) -> bool {
        self.device.features().contains(wgpu::Features::FLOAT32_FILTERABLE)
    }

    /// Turns a lost device or a captured validation error into a [`GpuError`].
    ///
    /// # Errors
    /// [`GpuError::DeviceLost`] or [`GpuError::Validation`].
    pub fn check(&self) -> Result<(), GpuError> {
        if let Some(m) = self.lost.lock().ok().and_then(|s| s.clone()) {
            return Err(GpuError::DeviceLost(m));
        }
        if let Some(m) = self.errors.lock().ok().and_then(|mut s| s.take()) {
            return Err(GpuError::Validation(m));
        }
        Ok(())
    }

    /// Blocks until the queue is idle.
    ///
    /// # Errors
    /// [`GpuError::Poll`] (a timeout or a lost device), or what [`GpuContext::check`] reports.
    pub fn wait_idle(&self) -> Result<(), GpuError> {
        self.device.poll(wgpu::PollType::wait_indefinitely()).map_err(|e| GpuError::Poll(e.to_string()))?;
        self.check()
    }
}

/// One line about an adapter.
pub fn describe(info: &wgpu::AdapterInfo) -> String {
    let driver = [info.driver.as_str(), info.driver_info.as_str()].iter().filter(|s| !s.is_empty()).copied().collect::<Vec<_>>().join(" ");
    format!("{} ({:?}, {:?}{})", info.name, info.backend, info.device_type, if driver.is_empty() { String::new() } else { format!(", {driver}") })
}

/// The adapter [`GpuContext::new_headless`] would pick, described in one line.
///
/// # Errors
/// No adapter found.
pub fn adapter_info() -> Result<String, GpuError> {
    pollster::block_on(async {
        let instance = create_instance(None);
        let adapter = select_adapter(&instance, None).await?;
        Ok(describe(&adapter.get_info()))
    })
}
