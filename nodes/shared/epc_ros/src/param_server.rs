//! The ROS 2 parameter services (`~/list_parameters`, `~/get_parameters`,
//! `~/set_parameters`, `~/set_parameters_atomically`, `~/describe_parameters`,
//! `~/get_parameter_types`) and `/parameter_events`, served from a [`ParamStore`], so that
//! rclpy's parameter client and `ros2 param` list, get, describe (with unit, range and
//! description) and set them. ros2-client's own parameter services are not used: they cannot
//! describe parameters or validate a set as a whole.

use std::sync::Arc;

use epc_msgs::rcl_interfaces::{msg as rcl, srv};
use epc_msgs::RosService;
use ros2_client::dds::rustdds::DomainParticipant;
use ros2_client::{Name, Node, Publisher, Server, ServiceMapping};

use crate::log::Logger;
use crate::params::{param_type, NodeParams, ParamStore, ParamValue, Range};
use crate::qos;
use crate::reply::ReplyGate;

pub fn to_msg(v: &ParamValue) -> rcl::ParameterValue {
    let mut m = rcl::ParameterValue { r#type: v.type_id(), ..Default::default() };
    match v {
        ParamValue::Bool(x) => m.bool_value = *x,
        ParamValue::Integer(x) => m.integer_value = *x,
        ParamValue::Double(x) => m.double_value = *x,
        ParamValue::String(x) => m.string_value = x.clone(),
        ParamValue::ByteArray(x) => m.byte_array_value = x.clone(),
        ParamValue::BoolArray(x) => m.bool_array_value = x.clone(),
        ParamValue::IntegerArray(x) => m.integer_array_value = x.clone(),
        ParamValue::DoubleArray(x) => m.double_array_value = x.clone(),
        ParamValue::StringArray(x) => m.string_array_value = x.clone(),
    }
    m
}

pub fn from_msg(m: &rcl::ParameterValue) -> Result<ParamValue, String> {
    use param_type::*;
    Ok(match m.r#type {
        BOOL => ParamValue::Bool(m.bool_value),
        INTEGER => ParamValue::Integer(m.integer_value),
        DOUBLE => ParamValue::Double(m.double_value),
        STRING => ParamValue::String(m.string_value.clone()),
        BYTE_ARRAY => ParamValue::ByteArray(m.byte_array_value.clone()),
        BOOL_ARRAY => ParamValue::BoolArray(m.bool_array_value.clone()),
        INTEGER_ARRAY => ParamValue::IntegerArray(m.integer_array_value.clone()),
        DOUBLE_ARRAY => ParamValue::DoubleArray(m.double_array_value.clone()),
        STRING_ARRAY => ParamValue::StringArray(m.string_array_value.clone()),
        NOT_SET => return Err("deleting (setting to NOT_SET) a declared parameter is not allowed".into()),
        t => return Err(format!("unknown parameter type {t}")),
    })
}

fn describe<P: NodeParams>(store: &ParamStore<P>, name: &str) -> rcl::ParameterDescriptor {
    let Some(spec) = store.spec(name) else {
        return rcl::ParameterDescriptor { name: name.into(), ..Default::default() };
    };
    let mut d = rcl::ParameterDescriptor {
        name: name.into(),
        r#type: spec.default.type_id(),
        description: spec.full_description(),
        read_only: spec.read_only,
        ..Default::default()
    };
    match spec.range {
        Some(Range::Double { min, max }) => {
            d.floating_point_range = vec![rcl::FloatingPointRange { from_value: min, to_value: max, step: 0.0 }]
        }
        Some(Range::Integer { min, max }) => {
            d.integer_range = vec![rcl::IntegerRange { from_value: min, to_value: max, step: 0 }]
        }
        None => {}
    }
    if !spec.unit.is_empty() {
        d.additional_constraints = format!("unit: {}", spec.unit);
    }
    d
}

/// `ListParameters` semantics of rcl: with no prefixes, names of at most `depth` dot-separated
/// levels (0 = all); with prefixes, names under any prefix within `depth` below it.
fn list<P: NodeParams>(store: &ParamStore<P>, prefixes: &[String], depth: u64) -> rcl::ListParametersResult {
    let levels = |s: &str| s.matches('.').count() as u64 + 1;
    let mut result = rcl::ListParametersResult::default();
    for spec in store.specs() {
        let name = &spec.name;
        let ok = if prefixes.is_empty() {
            depth == 0 || levels(name) <= depth
        } else {
            prefixes.iter().any(|p| {
                name == p || name.strip_prefix(&format!("{p}.")).is_some_and(|rest| depth == 0 || levels(rest) <= depth)
            })
        };
        if ok {
            result.names.push(name.clone());
            if let Some((prefix, _)) = name.rsplit_once('.') {
                if !result.prefixes.iter().any(|p| p == prefix) {
                    result.prefixes.push(prefix.to_string());
                }
            }
        }
    }
    result
}

type Srv<S> = Server<<S as RosService>::Request, <S as RosService>::Response>;

fn server<S: RosService>(
    node: &mut Node,
    participant: &DomainParticipant,
    fqn: &str,
    suffix: &str,
) -> anyhow::Result<(Srv<S>, ReplyGate)>
where
    S::Request: Clone,
{
    let name = Name::parse(&format!("{fqn}/{suffix}")).map_err(|e| anyhow::anyhow!("{fqn}/{suffix}: {e:?}"))?;
    let server = node.create_server::<S::Request, S::Response>(
        ServiceMapping::Enhanced,
        &name,
        &S::service_type_name(),
        qos::services(),
        qos::services(),
    )?;
    let replies = ReplyGate::service(participant.clone(), &name.to_string());
    Ok((server, replies))
}

/// Create the six services and spawn their handlers on the current tokio runtime.
pub fn start<P: NodeParams>(
    node: &mut Node,
    participant: &DomainParticipant,
    fully_qualified_name: &str,
    store: Arc<ParamStore<P>>,
    logger: Logger,
    clock: crate::clock::RosClock,
) -> anyhow::Result<()> {
    let fqn = fully_qualified_name;
    let events_topic = node.create_topic(
        &Name::new("/", "parameter_events").map_err(|e| anyhow::anyhow!("{e:?}"))?,
        <rcl::ParameterEvent as epc_msgs::RosMessage>::message_type_name(),
        &qos::reliable(),
    )?;
    let events: Arc<Publisher<rcl::ParameterEvent>> =
        Arc::new(node.create_publisher(&events_topic, Some(qos::reliable()))?);

    macro_rules! serve {
        ($srv:ty, $suffix:expr, |$req:ident, $store:ident, $ctx:ident| $body:expr) => {{
            let (s, replies) = server::<$srv>(node, participant, fqn, $suffix)?;
            #[allow(unused_variables)]
            let $store = Arc::clone(&store);
            let ctx_store = Arc::clone(&store);
            let (logger, events, clock) = (logger.clone(), Arc::clone(&events), clock.clone());
            let node_name = fqn.to_string();
            tokio::spawn(async move {
                loop {
                    match s.async_receive_request().await {
                        Ok((id, $req)) => {
                            #[allow(unused_variables)]
                            let $ctx = SetContext {
                                store: &ctx_store,
                                logger: &logger,
                                events: &events,
                                clock: &clock,
                                node_name: &node_name,
                            };
                            let response = $body;
                            replies.service_reply(&id).await.report(&logger, $suffix);
                            if let Err(e) = s.async_send_response(id, response).await {
                                logger.warn_throttled(
                                    concat!("param_srv_", $suffix),
                                    &format!("{}: cannot send response: {e:?}", $suffix),
                                );
                            }
                        }
                        Err(e) => logger.warn_throttled(
                            concat!("param_srv_rx_", $suffix),
                            &format!("{}: bad request: {e:?}", $suffix),
                        ),
                    }
                }
            });
        }};
    }

    serve!(srv::ListParameters, "list_parameters", |req, store, ctx| {
        srv::ListParametersResponse { result: list(&store, &req.prefixes, req.depth) }
    });
    serve!(srv::GetParameters, "get_parameters", |req, store, ctx| {
        srv::GetParametersResponse {
            values: req.names.iter().map(|n| store.value(n).map(|v| to_msg(&v)).unwrap_or_default()).collect(),
        }
    });
    serve!(srv::GetParameterTypes, "get_parameter_types", |req, store, ctx| {
        srv::GetParameterTypesResponse {
            types: req
                .names
                .iter()
                .map(|n| store.value(n).map(|v| v.type_id()).unwrap_or(param_type::NOT_SET))
                .collect(),
        }
    });
    serve!(srv::DescribeParameters, "describe_parameters", |req, store, ctx| {
        srv::DescribeParametersResponse { descriptors: req.names.iter().map(|n| describe(&store, n)).collect() }
    });
    serve!(srv::SetParameters, "set_parameters", |req, store, ctx| {
        // Each parameter is set on its own, as rcl's set_parameters does.
        let results = req.parameters.iter().map(|p| apply(ctx, std::slice::from_ref(p))).collect();
        srv::SetParametersResponse { results }
    });
    serve!(srv::SetParametersAtomically, "set_parameters_atomically", |req, store, ctx| {
        srv::SetParametersAtomicallyResponse { result: apply(ctx, &req.parameters) }
    });
    Ok(())
}

/// What applying a set of parameters needs: the store, the log, `/parameter_events` and the
/// node's clock and name for the event.
struct SetContext<'a, P: NodeParams> {
    store: &'a Arc<ParamStore<P>>,
    logger: &'a Logger,
    events: &'a Arc<Publisher<rcl::ParameterEvent>>,
    clock: &'a crate::clock::RosClock,
    node_name: &'a String,
}

impl<P: NodeParams> Clone for SetContext<'_, P> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<P: NodeParams> Copy for SetContext<'_, P> {}

fn apply<P: NodeParams>(ctx: SetContext<'_, P>, params: &[rcl::Parameter]) -> rcl::SetParametersResult {
    let SetContext { store, logger, events, clock, node_name } = ctx;
    let updates: Result<Vec<(String, ParamValue)>, String> = params
        .iter()
        .map(|p| from_msg(&p.value).map(|v| (p.name.clone(), v)).map_err(|e| format!("parameter `{}`: {e}", p.name)))
        .collect();
    match updates.and_then(|u| store.set_all(&u)) {
        Ok(changes) => {
            let text: Vec<String> = changes.changed.iter().map(|(n, v)| format!("{n} = {v}")).collect();
            logger.info(&format!("parameters set: {}", text.join(", ")));
            let event = rcl::ParameterEvent {
                stamp: clock.now(),
                node: node_name.clone(),
                changed_parameters: changes
                    .changed
                    .iter()
                    .map(|(n, v)| rcl::Parameter { name: n.clone(), value: to_msg(v) })
                    .collect(),
                ..Default::default()
            };
            if let Err(e) = events.publish(event) {
                logger.warn_throttled("parameter_events", &format!("cannot publish /parameter_events: {e:?}"));
            }
            rcl::SetParametersResult { successful: true, reason: String::new() }
        }
        Err(reason) => {
            logger.warn(&format!("refused parameter set: {reason}"));
            rcl::SetParametersResult { successful: false, reason }
        }
    }
}
