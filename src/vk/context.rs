//! Instance, physical-device choice, logical device, the one compute queue, the allocator and the
//! validation messenger.

use std::ffi::{c_void, CStr, CString};
use std::mem::ManuallyDrop;
use std::sync::atomic::{AtomicU32, Ordering};
use std::sync::{Arc, Mutex};

use anyhow::{anyhow, bail, Context as _, Result};
use ash::vk;
use gpu_allocator::vulkan::{Allocator, AllocatorCreateDesc};

const VALIDATION_LAYER: &CStr = c"VK_LAYER_KHRONOS_validation";

/// How the user asked for a device.
#[derive(Clone, Debug, Default)]
pub struct ContextOptions {
    /// Enable `VK_LAYER_KHRONOS_validation` and count its warnings and errors.
    pub validate: bool,
    /// `INDEX` or a case-insensitive substring of the device name.
    pub device: Option<String>,
}

impl ContextOptions {
    /// Validation on when asked, or when `SHADOWGUIDE_VALIDATE=1`.
    pub fn from_cli(validate: bool, device: Option<String>) -> Self {
        let env = std::env::var("SHADOWGUIDE_VALIDATE").is_ok_and(|v| v == "1");
        Self { validate: validate || env, device }
    }
}

/// What `shadowguide devices` prints about one physical device.
#[derive(Clone, Debug)]
pub struct DeviceInfo {
    pub index: usize,
    pub name: String,
    pub device_type: vk::PhysicalDeviceType,
    pub api_version: u32,
    pub driver: String,
    pub max_storage_buffer_range: u32,
    /// Elements a texel buffer view may cover (`maxTexelBufferElements`).
    pub max_texel_buffer_elements: u32,
    /// Where a texel buffer view may start, in bytes (`minTexelBufferOffsetAlignment`).
    pub min_texel_buffer_offset_alignment: u64,
    pub max_uniform_buffer_range: u32,
    pub max_workgroup_invocations: u32,
    pub max_workgroup_count: [u32; 3],
    pub subgroup_size: u32,
    pub timestamp_period_ns: f32,
    pub timestamp_valid_bits: u32,
    pub heap_bytes: u64,
    pub non_coherent_atom_size: u64,
    /// `VK_EXT_shader_atomic_float` with `shaderBufferFloat32AtomicAdd`: float atomic adds in
    /// storage buffers (enabled on the device when present; the learning passes then use them).
    pub float_atomic_add: bool,
    /// Why this device cannot run shadowguide, if it cannot.
    pub unsupported: Option<String>,
}

impl DeviceInfo {
    pub fn type_name(&self) -> &'static str {
        match self.device_type {
            vk::PhysicalDeviceType::DISCRETE_GPU => "discrete GPU",
            vk::PhysicalDeviceType::INTEGRATED_GPU => "integrated GPU",
            vk::PhysicalDeviceType::VIRTUAL_GPU => "virtual GPU",
            vk::PhysicalDeviceType::CPU => "CPU",
            _ => "other",
        }
    }

    /// Whether this is a CPU implementation (lavapipe, SwiftShader): the CPU twin may be faster.
    pub fn is_cpu(&self) -> bool {
        self.device_type == vk::PhysicalDeviceType::CPU
    }

    pub fn api_string(&self) -> String {
        format!(
            "{}.{}.{}",
            vk::api_version_major(self.api_version),
            vk::api_version_minor(self.api_version),
            vk::api_version_patch(self.api_version)
        )
    }

    /// Lower is preferred: real GPUs first, the CPU device last.
    fn preference(&self) -> u32 {
        match self.device_type {
            vk::PhysicalDeviceType::DISCRETE_GPU => 0,
            vk::PhysicalDeviceType::INTEGRATED_GPU => 1,
            vk::PhysicalDeviceType::VIRTUAL_GPU => 2,
            vk::PhysicalDeviceType::CPU => 3,
            _ => 4,
        }
    }
}

/// Validation messages seen so far. Tests fail when `problems()` is not zero.
#[derive(Default)]
pub struct ValidationLog {
    warnings: AtomicU32,
    errors: AtomicU32,
    messages: Mutex<Vec<String>>,
}

impl ValidationLog {
    pub fn problems(&self) -> u32 {
        self.warnings.load(Ordering::SeqCst) + self.errors.load(Ordering::SeqCst)
    }
    pub fn messages(&self) -> Vec<String> {
        self.messages.lock().unwrap().clone()
    }
}

unsafe extern "system" fn on_validation_message(
    severity: vk::DebugUtilsMessageSeverityFlagsEXT,
    _types: vk::DebugUtilsMessageTypeFlagsEXT,
    data: *const vk::DebugUtilsMessengerCallbackDataEXT<'_>,
    user: *mut c_void,
) -> vk::Bool32 {
    let log = unsafe { &*(user as *const ValidationLog) };
    let text = unsafe { data.as_ref() }
        .and_then(|d| unsafe { d.message_as_c_str() })
        .map(|m| m.to_string_lossy().into_owned())
        .unwrap_or_default();
    if severity.contains(vk::DebugUtilsMessageSeverityFlagsEXT::ERROR) {
        log.errors.fetch_add(1, Ordering::SeqCst);
        log::error!("vulkan validation: {text}");
    } else {
        log.warnings.fetch_add(1, Ordering::SeqCst);
        log::warn!("vulkan validation: {text}");
    }
    log.messages.lock().unwrap().push(text);
    vk::FALSE
}

/// The compute queue's command pool, and the command buffer and fence of the last submission,
/// which are freed only once the next submission has completed. The validation layer (Debian's
/// 1.3.239) retires submissions on a thread of its own, which still holds a submission's objects
/// for a moment after its fence has signalled: 100k small submissions freed at once, three
/// processes side by side, corrupted the heap or crashed inside the layer in 4 of 9 processes
/// (none of 6 without the layer), freed one submission later in none of 9. The same crash hit
/// tests/furnace.rs now and then.
pub(crate) struct Commands {
    pub pool: vk::CommandPool,
    pub spent: Option<(vk::CommandBuffer, vk::Fence)>,
}

pub(crate) struct Inner {
    /// Keeps the Vulkan loader loaded for as long as the instance lives.
    pub _entry: ash::Entry,
    pub instance: ash::Instance,
    pub device: ash::Device,
    pub queue: Mutex<vk::Queue>,
    pub allocator: ManuallyDrop<Mutex<Allocator>>,
    pub info: DeviceInfo,
    pub debug_instance: Option<(ash::ext::debug_utils::Instance, vk::DebugUtilsMessengerEXT)>,
    pub debug_device: Option<ash::ext::debug_utils::Device>,
    pub validation: Box<ValidationLog>,
    pub commands: Mutex<Commands>,
    pub descriptor_pool: Mutex<vk::DescriptorPool>,
}

impl Drop for Inner {
    fn drop(&mut self) {
        unsafe {
            let _ = self.device.device_wait_idle();
            self.device.destroy_descriptor_pool(*self.descriptor_pool.get_mut().unwrap(), None);
            let commands = self.commands.get_mut().unwrap();
            if let Some((_, fence)) = commands.spent.take() {
                self.device.destroy_fence(fence, None);
            }
            self.device.destroy_command_pool(commands.pool, None);
            // The allocator frees its memory blocks through the device: drop it first.
            ManuallyDrop::drop(&mut self.allocator);
            self.device.destroy_device(None);
            if let Some((loader, messenger)) = self.debug_instance.take() {
                loader.destroy_debug_utils_messenger(messenger, None);
            }
            self.instance.destroy_instance(None);
        }
    }
}

/// The Vulkan device shadowguide runs on. Cheap to clone; buffers and pipelines keep it alive.
#[derive(Clone)]
pub struct Context {
    pub(crate) inner: Arc<Inner>,
}

fn load_entry() -> Result<ash::Entry> {
    unsafe { ash::Entry::load() }.map_err(|e| {
        anyhow!(
            "cannot load the Vulkan loader ({e}). Install a Vulkan driver: on Debian \
             `apt-get install libvulkan1 mesa-vulkan-drivers` gives the CPU device lavapipe"
        )
    })
}

fn layer_available(entry: &ash::Entry, name: &CStr) -> bool {
    unsafe { entry.enumerate_instance_layer_properties() }
        .unwrap_or_default()
        .iter()
        .any(|l| l.layer_name_as_c_str().is_ok_and(|n| n == name))
}

fn extension_available(entry: &ash::Entry, name: &CStr) -> bool {
    unsafe { entry.enumerate_instance_extension_properties(None) }
        .unwrap_or_default()
        .iter()
        .any(|e| e.extension_name_as_c_str().is_ok_and(|n| n == name))
}

/// Whether `VK_LAYER_KHRONOS_validation` is installed (Debian: `vulkan-validationlayers`).
pub fn validation_layer_installed() -> bool {
    load_entry().is_ok_and(|e| layer_available(&e, VALIDATION_LAYER))
}

fn create_instance(entry: &ash::Entry, validate: bool, debug_utils: bool) -> Result<ash::Instance> {
    let app = vk::ApplicationInfo::default()
        .application_name(c"shadowguide")
        .engine_name(c"shadowguide")
        .api_version(vk::API_VERSION_1_2);
    let mut layers = Vec::new();
    if validate {
        layers.push(VALIDATION_LAYER.as_ptr());
    }
    let mut extensions = Vec::new();
    if debug_utils {
        extensions.push(ash::ext::debug_utils::NAME.as_ptr());
    }
    let info = vk::InstanceCreateInfo::default()
        .application_info(&app)
        .enabled_layer_names(&layers)
        .enabled_extension_names(&extensions);
    unsafe { entry.create_instance(&info, None) }.context("vkCreateInstance failed: is a Vulkan 1.2 driver installed?")
}

/// The storage bindings of the path tracer's passes (`PtBuffers::slots` in
/// src/render/path_tracer.rs; a unit test there keeps the two equal): a device with fewer per stage
/// is listed as unusable, so that device selection passes it over.
pub const MIN_STORAGE_BUFFERS_PER_STAGE: u32 = 22;

fn describe(instance: &ash::Instance, index: usize, pd: vk::PhysicalDevice) -> DeviceInfo {
    let mut subgroup = vk::PhysicalDeviceSubgroupProperties::default();
    let mut driver = vk::PhysicalDeviceDriverProperties::default();
    let mut props2 = vk::PhysicalDeviceProperties2::default().push_next(&mut subgroup).push_next(&mut driver);
    unsafe { instance.get_physical_device_properties2(pd, &mut props2) };
    let props = props2.properties;
    let limits = props.limits;
    let mem = unsafe { instance.get_physical_device_memory_properties(pd) };
    let heap_bytes = mem.memory_heaps[..mem.memory_heap_count as usize]
        .iter()
        .filter(|h| h.flags.contains(vk::MemoryHeapFlags::DEVICE_LOCAL))
        .map(|h| h.size)
        .max()
        .unwrap_or(0);
    let queue_family = compute_queue_family(instance, pd);
    let timestamp_valid_bits = queue_family
        .map(|f| unsafe { instance.get_physical_device_queue_family_properties(pd) }[f as usize].timestamp_valid_bits)
        .unwrap_or(0);

    let mut f12 = vk::PhysicalDeviceVulkan12Features::default();
    let mut atomic_float = vk::PhysicalDeviceShaderAtomicFloatFeaturesEXT::default();
    let has_atomic_float = device_extension_available(instance, pd, ash::ext::shader_atomic_float::NAME);
    let mut f2 = vk::PhysicalDeviceFeatures2::default().push_next(&mut f12);
    if has_atomic_float {
        f2 = f2.push_next(&mut atomic_float);
    }
    unsafe { instance.get_physical_device_features2(pd, &mut f2) };
    let float_atomic_add = has_atomic_float && atomic_float.shader_buffer_float32_atomic_add == vk::TRUE;
    let unsupported = if props.api_version < vk::API_VERSION_1_2 {
        Some("Vulkan 1.2 or newer is required".to_string())
    } else if queue_family.is_none() {
        Some("no compute queue".to_string())
    } else if f12.buffer_device_address == vk::FALSE {
        Some("bufferDeviceAddress is not supported".to_string())
    } else if limits.max_per_stage_descriptor_storage_buffers < MIN_STORAGE_BUFFERS_PER_STAGE {
        Some(format!(
            "{} storage buffers per shader stage, where the path tracer's passes bind {MIN_STORAGE_BUFFERS_PER_STAGE}",
            limits.max_per_stage_descriptor_storage_buffers
        ))
    } else if !subgroup.supported_stages.contains(vk::ShaderStageFlags::COMPUTE)
        || !subgroup.supported_operations.contains(vk::SubgroupFeatureFlags::BALLOT)
    {
        // The path tracer's queues take one atomic per subgroup (pt_common.glsl's queue_path).
        Some("subgroup ballot in compute shaders is not supported".to_string())
    } else {
        None
    };
    let cstr = |s: &[std::ffi::c_char]| unsafe { CStr::from_ptr(s.as_ptr()) }.to_string_lossy().into_owned();
    DeviceInfo {
        index,
        name: cstr(&props.device_name),
        device_type: props.device_type,
        api_version: props.api_version,
        driver: format!("{} {}", cstr(&driver.driver_name), cstr(&driver.driver_info)),
        max_storage_buffer_range: limits.max_storage_buffer_range,
        max_texel_buffer_elements: limits.max_texel_buffer_elements,
        min_texel_buffer_offset_alignment: limits.min_texel_buffer_offset_alignment.max(1),
        max_uniform_buffer_range: limits.max_uniform_buffer_range,
        max_workgroup_invocations: limits.max_compute_work_group_invocations,
        max_workgroup_count: limits.max_compute_work_group_count,
        subgroup_size: subgroup.subgroup_size,
        timestamp_period_ns: limits.timestamp_period,
        timestamp_valid_bits,
        heap_bytes,
        non_coherent_atom_size: limits.non_coherent_atom_size.max(1),
        float_atomic_add,
        unsupported,
    }
}

fn device_extension_available(instance: &ash::Instance, pd: vk::PhysicalDevice, name: &CStr) -> bool {
    let extensions = unsafe { instance.enumerate_device_extension_properties(pd) }.unwrap_or_default();
    extensions.iter().any(|e| e.extension_name_as_c_str().is_ok_and(|n| n == name))
}

fn compute_queue_family(instance: &ash::Instance, pd: vk::PhysicalDevice) -> Option<u32> {
    let families = unsafe { instance.get_physical_device_queue_family_properties(pd) };
    families.iter().position(|f| f.queue_flags.contains(vk::QueueFlags::COMPUTE)).map(|i| i as u32)
}

/// Every physical device, in the loader's order.
pub fn list_devices() -> Result<Vec<DeviceInfo>> {
    let entry = load_entry()?;
    let instance = create_instance(&entry, false, false)?;
    let devices = unsafe { instance.enumerate_physical_devices() };
    let result = devices
        .map(|ds| ds.iter().enumerate().map(|(i, &pd)| describe(&instance, i, pd)).collect())
        .context("vkEnumeratePhysicalDevices failed");
    unsafe { instance.destroy_instance(None) };
    result
}

fn choose_device(infos: &[DeviceInfo], wanted: Option<&str>) -> Result<usize> {
    let usable = |d: &&DeviceInfo| d.unsupported.is_none();
    let listing = || {
        infos.iter().map(|d| format!("  {}: {} ({})", d.index, d.name, d.type_name())).collect::<Vec<_>>().join("\n")
    };
    let chosen = match wanted {
        Some(w) => {
            let found = match w.parse::<usize>() {
                Ok(i) => infos.get(i),
                Err(_) => {
                    let lw = w.to_lowercase();
                    infos.iter().find(|d| d.name.to_lowercase().contains(&lw))
                }
            };
            let d = found
                .ok_or_else(|| anyhow!("no Vulkan device matches --device {w:?}; the devices are:\n{}", listing()))?;
            if let Some(why) = &d.unsupported {
                bail!("device {} ({}) cannot run shadowguide: {why}", d.index, d.name);
            }
            d
        }
        None => infos.iter().filter(usable).min_by_key(|d| (d.preference(), d.index)).ok_or_else(|| {
            anyhow!(
                "no usable Vulkan device (Vulkan 1.2 with a compute queue, \
                     bufferDeviceAddress, subgroup ballot and {MIN_STORAGE_BUFFERS_PER_STAGE} storage buffers per stage). Devices found:\n{}\nOn Debian, \
                     `apt-get install mesa-vulkan-drivers` gives the CPU device lavapipe",
                if infos.is_empty() { "  (none)".to_string() } else { listing() }
            )
        })?,
    };
    Ok(chosen.index)
}

impl Context {
    pub fn new(options: &ContextOptions) -> Result<Self> {
        let entry = load_entry()?;
        let validate = options.validate;
        if validate && !layer_available(&entry, VALIDATION_LAYER) {
            bail!(
                "validation was requested but VK_LAYER_KHRONOS_validation is not installed \
                 (Debian: apt-get install vulkan-validationlayers)"
            );
        }
        let debug_utils = extension_available(&entry, ash::ext::debug_utils::NAME);
        let instance = create_instance(&entry, validate, debug_utils)?;
        let validation = Box::<ValidationLog>::default();
        let debug_instance = if debug_utils && validate {
            let loader = ash::ext::debug_utils::Instance::new(&entry, &instance);
            let info = vk::DebugUtilsMessengerCreateInfoEXT::default()
                .message_severity(
                    vk::DebugUtilsMessageSeverityFlagsEXT::WARNING | vk::DebugUtilsMessageSeverityFlagsEXT::ERROR,
                )
                .message_type(
                    vk::DebugUtilsMessageTypeFlagsEXT::GENERAL
                        | vk::DebugUtilsMessageTypeFlagsEXT::VALIDATION
                        | vk::DebugUtilsMessageTypeFlagsEXT::PERFORMANCE,
                )
                .pfn_user_callback(Some(on_validation_message))
                .user_data(&*validation as *const ValidationLog as *mut c_void);
            let messenger = unsafe { loader.create_debug_utils_messenger(&info, None) }
                .context("vkCreateDebugUtilsMessengerEXT failed")?;
            Some((loader, messenger))
        } else {
            None
        };

        let physicals =
            unsafe { instance.enumerate_physical_devices() }.context("vkEnumeratePhysicalDevices failed")?;
        let infos: Vec<DeviceInfo> = physicals.iter().enumerate().map(|(i, &pd)| describe(&instance, i, pd)).collect();
        let index = choose_device(&infos, options.device.as_deref())?;
        let physical = physicals[index];
        let info = infos[index].clone();
        let queue_family = compute_queue_family(&instance, physical).unwrap();

        let priorities = [1.0f32];
        let queue_info =
            [vk::DeviceQueueCreateInfo::default().queue_family_index(queue_family).queue_priorities(&priorities)];
        let mut f12 = vk::PhysicalDeviceVulkan12Features::default().buffer_device_address(true);
        let mut atomic_float = vk::PhysicalDeviceShaderAtomicFloatFeaturesEXT::default()
            .shader_buffer_float32_atomic_add(info.float_atomic_add);
        let features = vk::PhysicalDeviceFeatures::default();
        let extensions =
            if info.float_atomic_add { vec![ash::ext::shader_atomic_float::NAME.as_ptr()] } else { Vec::new() };
        let mut device_info = vk::DeviceCreateInfo::default()
            .queue_create_infos(&queue_info)
            .enabled_features(&features)
            .enabled_extension_names(&extensions)
            .push_next(&mut f12);
        if info.float_atomic_add {
            device_info = device_info.push_next(&mut atomic_float);
        }
        let device = {
            let _creating = super::DRIVER_INIT_LOCK.lock().unwrap_or_else(|e| e.into_inner());
            unsafe { instance.create_device(physical, &device_info, None) }
        }
        .with_context(|| format!("vkCreateDevice failed on {}", info.name))?;
        let queue = unsafe { device.get_device_queue(queue_family, 0) };

        let allocator = Allocator::new(&AllocatorCreateDesc {
            instance: instance.clone(),
            device: device.clone(),
            physical_device: physical,
            debug_settings: Default::default(),
            buffer_device_address: true,
            allocation_sizes: Default::default(),
        })
        .context("creating the GPU memory allocator")?;

        let command_pool = unsafe {
            device.create_command_pool(
                &vk::CommandPoolCreateInfo::default()
                    .queue_family_index(queue_family)
                    .flags(vk::CommandPoolCreateFlags::RESET_COMMAND_BUFFER),
                None,
            )
        }?;
        let pool_sizes = [
            vk::DescriptorPoolSize { ty: vk::DescriptorType::STORAGE_BUFFER, descriptor_count: 4096 },
            vk::DescriptorPoolSize { ty: vk::DescriptorType::UNIFORM_TEXEL_BUFFER, descriptor_count: 1024 },
            vk::DescriptorPoolSize { ty: vk::DescriptorType::STORAGE_TEXEL_BUFFER, descriptor_count: 64 },
            vk::DescriptorPoolSize { ty: vk::DescriptorType::UNIFORM_BUFFER, descriptor_count: 256 },
        ];
        let descriptor_pool = unsafe {
            device.create_descriptor_pool(
                &vk::DescriptorPoolCreateInfo::default()
                    .flags(vk::DescriptorPoolCreateFlags::FREE_DESCRIPTOR_SET)
                    .max_sets(512)
                    .pool_sizes(&pool_sizes),
                None,
            )
        }?;
        let debug_device = debug_utils.then(|| ash::ext::debug_utils::Device::new(&instance, &device));

        log::info!(
            "Vulkan device {}: {} ({}, Vulkan {}, {})",
            info.index,
            info.name,
            info.type_name(),
            info.api_string(),
            info.driver
        );
        Ok(Self {
            inner: Arc::new(Inner {
                _entry: entry,
                instance,
                device,
                queue: Mutex::new(queue),
                allocator: ManuallyDrop::new(Mutex::new(allocator)),
                info,
                debug_instance,
                debug_device,
                validation,
                commands: Mutex::new(Commands { pool: command_pool, spent: None }),
                descriptor_pool: Mutex::new(descriptor_pool),
            }),
        })
    }

    pub fn device(&self) -> &ash::Device {
        &self.inner.device
    }

    pub fn info(&self) -> &DeviceInfo {
        &self.inner.info
    }

    pub fn validation(&self) -> &ValidationLog {
        &self.inner.validation
    }

    /// Whether the validation layer is active on this context.
    pub fn validating(&self) -> bool {
        self.inner.debug_instance.is_some()
    }

    /// Gives a Vulkan object a name that debuggers and validation messages show.
    pub fn name_object<H: vk::Handle>(&self, handle: H, name: &str) {
        if let Some(dbg) = &self.inner.debug_device {
            let Ok(cname) = CString::new(name) else {
                return;
            };
            let info = vk::DebugUtilsObjectNameInfoEXT::default().object_handle(handle).object_name(&cname);
            let _ = unsafe { dbg.set_debug_utils_object_name(&info) };
        }
    }
}
