//! [`export_fmi2!`]: the one macro an FMU crate invokes to export every FMI 2.0 function.

/// Exports all 44 FMI 2.0 functions (common, co-simulation and model exchange) as unmangled
/// C symbols over the model type `$model` (which implements [`crate::Model`]).
///
/// Invoke it once, in the `cdylib` crate's `lib.rs`:
/// ```ignore
/// netpocket_fmi::export_fmi2!(crate::fmi_binding::NetPocket);
/// ```
/// Exactly one invocation per linked binary: two would define the same symbols. Binaries
/// that only print the description (`src/bin/`) link the rlib, whose symbols are unused
/// there.
#[macro_export]
macro_rules! export_fmi2 {
    ($model:ty) => {
        const _: () = {
            use ::std::ffi::{c_char, c_int, c_void};
            use $crate::ffi as f;
            use $crate::ffi::{CallbackFunctions, EventInfo, Status};
            type M = $model;

            #[no_mangle]
            pub extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
                f::fmi2GetTypesPlatform()
            }
            #[no_mangle]
            pub extern "C" fn fmi2GetVersion() -> *const c_char {
                f::fmi2GetVersion()
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetDebugLogging(
                c: *mut c_void,
                on: c_int,
                n: usize,
                cats: *const *const c_char,
            ) -> Status {
                unsafe { f::fmi2SetDebugLogging::<M>(c, on, n, cats) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2Instantiate(
                name: *const c_char,
                ty: c_int,
                guid: *const c_char,
                res: *const c_char,
                cb: *const CallbackFunctions,
                visible: c_int,
                logging_on: c_int,
            ) -> *mut c_void {
                unsafe { f::fmi2Instantiate::<M>(name, ty, guid, res, cb, visible, logging_on) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2FreeInstance(c: *mut c_void) {
                unsafe { f::fmi2FreeInstance::<M>(c) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetupExperiment(
                c: *mut c_void,
                td: c_int,
                tol: f64,
                start: f64,
                sd: c_int,
                stop: f64,
            ) -> Status {
                unsafe { f::fmi2SetupExperiment::<M>(c, td, tol, start, sd, stop) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2EnterInitializationMode(c: *mut c_void) -> Status {
                unsafe { f::fmi2EnterInitializationMode::<M>(c) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2ExitInitializationMode(c: *mut c_void) -> Status {
                unsafe { f::fmi2ExitInitializationMode::<M>(c) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2Terminate(c: *mut c_void) -> Status {
                unsafe { f::fmi2Terminate::<M>(c) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2Reset(c: *mut c_void) -> Status {
                unsafe { f::fmi2Reset::<M>(c) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetReal(
                c: *mut c_void,
                vr: *const u32,
                n: usize,
                v: *mut f64,
            ) -> Status {
                unsafe { f::fmi2GetReal::<M>(c, vr, n, v) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetInteger(
                c: *mut c_void,
                vr: *const u32,
                n: usize,
                v: *mut c_int,
            ) -> Status {
                unsafe { f::fmi2GetInteger::<M>(c, vr, n, v) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetBoolean(
                c: *mut c_void,
                vr: *const u32,
                n: usize,
                v: *mut c_int,
            ) -> Status {
                unsafe { f::fmi2GetBoolean::<M>(c, vr, n, v) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetString(
                c: *mut c_void,
                vr: *const u32,
                n: usize,
                v: *mut *const c_char,
            ) -> Status {
                unsafe { f::fmi2GetString::<M>(c, vr, n, v) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetReal(
                c: *mut c_void,
                vr: *const u32,
                n: usize,
                v: *const f64,
            ) -> Status {
                unsafe { f::fmi2SetReal::<M>(c, vr, n, v) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetInteger(
                c: *mut c_void,
                vr: *const u32,
                n: usize,
                v: *const c_int,
            ) -> Status {
                unsafe { f::fmi2SetInteger::<M>(c, vr, n, v) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetBoolean(
                c: *mut c_void,
                vr: *const u32,
                n: usize,
                v: *const c_int,
            ) -> Status {
                unsafe { f::fmi2SetBoolean::<M>(c, vr, n, v) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetString(
                c: *mut c_void,
                vr: *const u32,
                n: usize,
                v: *const *const c_char,
            ) -> Status {
                unsafe { f::fmi2SetString::<M>(c, vr, n, v) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetFMUstate(
                c: *mut c_void,
                s: *mut *mut c_void,
            ) -> Status {
                unsafe { f::fmi2GetFMUstate::<M>(c, s) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetFMUstate(c: *mut c_void, s: *mut c_void) -> Status {
                unsafe { f::fmi2SetFMUstate::<M>(c, s) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2FreeFMUstate(
                c: *mut c_void,
                s: *mut *mut c_void,
            ) -> Status {
                unsafe { f::fmi2FreeFMUstate::<M>(c, s) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
                c: *mut c_void,
                s: *mut c_void,
                size: *mut usize,
            ) -> Status {
                unsafe { f::fmi2SerializedFMUstateSize::<M>(c, s, size) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SerializeFMUstate(
                c: *mut c_void,
                s: *mut c_void,
                b: *mut c_char,
                size: usize,
            ) -> Status {
                unsafe { f::fmi2SerializeFMUstate::<M>(c, s, b, size) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
                c: *mut c_void,
                b: *const c_char,
                size: usize,
                s: *mut *mut c_void,
            ) -> Status {
                unsafe { f::fmi2DeSerializeFMUstate::<M>(c, b, size, s) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
                c: *mut c_void,
                u: *const u32,
                nu: usize,
                k: *const u32,
                nk: usize,
                dk: *const f64,
                du: *mut f64,
            ) -> Status {
                unsafe { f::fmi2GetDirectionalDerivative::<M>(c, u, nu, k, nk, dk, du) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
                c: *mut c_void,
                vr: *const u32,
                n: usize,
                o: *const c_int,
                v: *const f64,
            ) -> Status {
                unsafe { f::fmi2SetRealInputDerivatives::<M>(c, vr, n, o, v) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
                c: *mut c_void,
                vr: *const u32,
                n: usize,
                o: *const c_int,
                v: *mut f64,
            ) -> Status {
                unsafe { f::fmi2GetRealOutputDerivatives::<M>(c, vr, n, o, v) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2DoStep(
                c: *mut c_void,
                t: f64,
                h: f64,
                ns: c_int,
            ) -> Status {
                unsafe { f::fmi2DoStep::<M>(c, t, h, ns) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2CancelStep(c: *mut c_void) -> Status {
                unsafe { f::fmi2CancelStep::<M>(c) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetStatus(
                c: *mut c_void,
                k: c_int,
                v: *mut Status,
            ) -> Status {
                unsafe { f::fmi2GetStatus::<M>(c, k, v) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetRealStatus(
                c: *mut c_void,
                k: c_int,
                v: *mut f64,
            ) -> Status {
                unsafe { f::fmi2GetRealStatus::<M>(c, k, v) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetIntegerStatus(
                c: *mut c_void,
                k: c_int,
                v: *mut c_int,
            ) -> Status {
                unsafe { f::fmi2GetIntegerStatus::<M>(c, k, v) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetBooleanStatus(
                c: *mut c_void,
                k: c_int,
                v: *mut c_int,
            ) -> Status {
                unsafe { f::fmi2GetBooleanStatus::<M>(c, k, v) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetStringStatus(
                c: *mut c_void,
                k: c_int,
                v: *mut *const c_char,
            ) -> Status {
                unsafe { f::fmi2GetStringStatus::<M>(c, k, v) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2EnterEventMode(c: *mut c_void) -> Status {
                unsafe { f::fmi2EnterEventMode::<M>(c) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2NewDiscreteStates(
                c: *mut c_void,
                e: *mut EventInfo,
            ) -> Status {
                unsafe { f::fmi2NewDiscreteStates::<M>(c, e) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2EnterContinuousTimeMode(c: *mut c_void) -> Status {
                unsafe { f::fmi2EnterContinuousTimeMode::<M>(c) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2CompletedIntegratorStep(
                c: *mut c_void,
                ns: c_int,
                e: *mut c_int,
                t: *mut c_int,
            ) -> Status {
                unsafe { f::fmi2CompletedIntegratorStep::<M>(c, ns, e, t) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetTime(c: *mut c_void, t: f64) -> Status {
                unsafe { f::fmi2SetTime::<M>(c, t) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetContinuousStates(
                c: *mut c_void,
                x: *const f64,
                n: usize,
            ) -> Status {
                unsafe { f::fmi2SetContinuousStates::<M>(c, x, n) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetDerivatives(
                c: *mut c_void,
                x: *mut f64,
                n: usize,
            ) -> Status {
                unsafe { f::fmi2GetDerivatives::<M>(c, x, n) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetEventIndicators(
                c: *mut c_void,
                x: *mut f64,
                n: usize,
            ) -> Status {
                unsafe { f::fmi2GetEventIndicators::<M>(c, x, n) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetContinuousStates(
                c: *mut c_void,
                x: *mut f64,
                n: usize,
            ) -> Status {
                unsafe { f::fmi2GetContinuousStates::<M>(c, x, n) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetNominalsOfContinuousStates(
                c: *mut c_void,
                x: *mut f64,
                n: usize,
            ) -> Status {
                unsafe { f::fmi2GetNominalsOfContinuousStates::<M>(c, x, n) }
            }

            /// The unload hook: glibc runs the functions in `.fini_array` when `dlclose`
            /// unmaps the library (and at process exit); it frees the library's lazily built
            /// statics ([`LibraryStatic`](crate::LibraryStatic)), which would otherwise stay
            /// behind in the importer's heap after each unload.
            #[cfg(target_os = "linux")]
            #[used]
            #[link_section = ".fini_array"]
            static FMI2_UNLOAD: extern "C" fn() = {
                extern "C" fn unload() {
                    // SAFETY: the library is being unloaded or the process is exiting;
                    // release_all itself keeps the statics while an instance is alive.
                    unsafe {
                        $crate::library_static::release_all();
                    }
                }
                unload
            };
        };
    };
}
